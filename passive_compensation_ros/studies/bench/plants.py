"""Section 8: one plant step, our RK4 against MuJoCo's."""

from __future__ import annotations

import numpy as np

from .common import robots, time_pair


def bench_plants(steps: int = 2000):
    """One plant step (1 ms, zero-order hold) of our RK4 and of MuJoCo's, interleaved."""
    from ...sim.plants import MujocoIntegrator
    from ...sim.robot import RK4Integrator

    out = []
    rng = np.random.default_rng(0)
    for name, model in robots():
        try:
            mj = MujocoIntegrator(model, 1e-3)
        except ValueError as exc:  # a model MuJoCo reads otherwise: say so, go on
            out.append({'robot': name, 'dof': model.n, 'skipped': str(exc)})
            continue
        rk = RK4Integrator(model, 1e-3)
        states = [(rng.uniform(-1, 1, model.n), rng.uniform(-1, 1, model.n)) for _ in range(50)]
        tau = np.zeros(model.n)
        t_rk, t_mj = time_pair(lambda q, v: rk.step(q, v, tau), lambda q, v: mj.step(q, v, tau),
                               states, max(1, steps // 50))
        out.append({'robot': name, 'dof': model.n, 'rk4_us': float(np.median(t_rk)),
                    'mujoco_us': float(np.median(t_mj)),
                    'mass_matrix_error': mj.mass_matrix_error})
    return out


def section_8(a) -> None:
    """Run and print section 8: the plants."""
    print('\n8. plant step (1 ms), us: our RK4 on Pinocchio vs MuJoCo RK4 (same run); '
          "MuJoCo's M(q) against Pinocchio's")
    print(f'   {"robot":33s} {"DOF":>3s} {"RK4":>7s} {"MuJoCo":>7s} {"M error":>9s}')
    for r in bench_plants():
        if 'skipped' in r:
            print(f'   {r["robot"]:33s} {r["dof"]:3d} skipped: {r["skipped"]}', flush=True)
            continue
        print(f'   {r["robot"]:33s} {r["dof"]:3d} {r["rk4_us"]:7.1f} {r["mujoco_us"]:7.1f} '
              f'{r["mass_matrix_error"]:9.1e}', flush=True)
