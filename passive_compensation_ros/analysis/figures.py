"""
The paper's figures (Fig. 6-8) of a recorded run (ROS-free).

The tip path in the x-y plane with arm snapshots (upper panel) and the energies over time (lower
panel).
"""

from __future__ import annotations

import numpy as np

from .metrics import push_mask, series
from ..fields.geometry import desired_geometry
from ..recording.runs import Run

#: |w| below this fraction of its median marks a pass near the potential's minimum (Fig. 7: the
#: sharpest jumps at 0.1-1 % of it, the steep turns at 3.6 s and 4.2 s at 12 % and 6 %).
NEAR_MINIMUM = 0.15


def plot(run: Run, out_dir: str, title: str = '', s: dict | None = None):
    """
    Write the run's figures into out_dir; return (paths, figures) to inspect.

    tip_path.png (the tip with arm snapshots), energies.png, control.png (beta against beta_0 and
    the applied torques; runs of ours), tracking.png (the tip's distance to a TaskCurveField's
    curve), and limits.png (each joint's clearance to its nearer limit, where a barrier was on or
    the arm came within LIMITS_FIGURE rad of a limit). Each title's second line is the run's
    configuration (Run.configuration).
    """
    import os

    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    s = s or series(run)
    os.makedirs(out_dir, exist_ok=True)
    t, cfg = s['t'], run.configuration()

    def titled(what):
        return f'{title} — {what}'.strip(' —') + f'\n{cfg}'

    fig1, ax = plt.subplots(figsize=(6.4, 6.0))
    _draw_tip_path(ax, run, s)
    figs = [fig1]
    paths = [_finish(fig1, ax, 'x [m]', 'y [m]', titled(f'tip path (arm every {t[-1] / 8:.1f} s)'),
                     os.path.join(out_dir, 'tip_path.png'))]
    fig2, ax2 = plt.subplots(figsize=(8.0, 4.0))
    _draw_energies(ax2, run, s)
    figs.append(fig2)
    paths.append(_finish(fig2, ax2, 't [s]', 'energy [J]', titled('energies (true arm model)'),
                         os.path.join(out_dir, 'energies.png')))
    et = s['energy_topic']
    if et and 'beta0' in et:
        fig3, (ax3, ax4) = plt.subplots(2, 1, figsize=(8.0, 5.6), sharex=True)
        _draw_beta(ax3, et)
        _draw_torques(ax4, s)
        ax3.set_title(titled('β against β₀ (eq. 13), and the applied torques'), fontsize=10)
        figs.append(fig3)
        paths.append(_finish(fig3, ax4, 't [s]', 'applied torque [N m]', None,
                             os.path.join(out_dir, 'control.png')))
    if s['curve_distance'] is not None:
        fig4, ax5 = plt.subplots(figsize=(8.0, 3.2))
        ax5.semilogy(t, np.maximum(s['curve_distance'], 1e-12), color='tab:blue',
                     label='tip to the desired curve')
        figs.append(fig4)
        paths.append(_finish(fig4, ax5, 't [s]', 'distance [m]', titled('tracking'),
                             os.path.join(out_dir, 'tracking.png')))
    fig5 = _limits_figure(plt, run, s)
    if fig5 is not None:
        figs.append(fig5)
        paths.append(_finish(fig5, fig5.axes[0], 't [s]', 'to the nearer limit [rad]',
                             titled('joint-limit clearance'), os.path.join(out_dir, 'limits.png')))
    return paths, tuple(figs)


#: limits.png is drawn for a run without a barrier that came this close to a limit [rad].
LIMITS_FIGURE = 0.1


def _limits_figure(plt, run: Run, s: dict):
    """Return limits.png's figure, or None: no barrier and never within LIMITS_FIGURE."""
    margin = run.parameters.get(run.controller_node, {}).get('limits.margin', 0.0)
    plant = run.plant_model()
    if not (plant.has_position_limits and s['q'].size):
        return None
    clear = np.minimum(s['q'] - plant.lower_limits, plant.upper_limits - s['q'])
    if not (margin or clear.min() < LIMITS_FIGURE):
        return None
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    _draw_clearance(ax, s['t'], clear, plant.joint_names, margin)
    return fig


def _draw_clearance(ax, t, clear, names, margin) -> None:
    near = [i for i in range(clear.shape[1]) if clear[:, i].min() < max(margin, LIMITS_FIGURE)]
    for i in near or range(clear.shape[1]):
        ax.plot(t, clear[:, i], lw=1.0, label=names[i])
    ax.axhline(0.0, color='k', lw=1.2, label='the limit')
    if margin:
        ax.axhline(margin, color='tab:red', ls='--', lw=0.8, label=f'barrier begins ({margin:g})')
    ax.set_ylim(bottom=min(-0.02, float(clear.min()) * 1.2))


def _draw_tip_path(ax, run: Run, s: dict) -> None:
    """Draw the tip's path (before, during and after the pushes), the curve or target, the arm."""
    plant = run.plant_model()
    t, tip = s['t'], s['tip']
    pulses = run.pulses()
    push = push_mask(t, pulses)
    kind, pts = desired_geometry(s['field'], plant)
    if kind == 'curve':  # the desired curve, in the same x-y projection
        ax.plot(pts[:, 0], pts[:, 1], '--', lw=1.2, color='tab:green', label='desired curve')
    if push.any():
        first = int(np.argmax(push))
        after = ~push & (np.arange(t.size) > first)
        ax.plot(tip[: first + 1, 0], tip[: first + 1, 1], '-', lw=0.8, color='tab:blue',
                label='tip before the push')
        ax.plot(np.where(after, tip[:, 0], np.nan), np.where(after, tip[:, 1], np.nan), '-',
                lw=0.8, color='tab:orange', label='tip after the push')
        ax.plot(np.where(push, tip[:, 0], np.nan), np.where(push, tip[:, 1], np.nan), '-',
                lw=2.0, color='tab:red', label='during the push')
    else:
        ax.plot(tip[:, 0], tip[:, 1], '-', lw=0.8, color='tab:blue', label='tip path')
    for i in np.linspace(0, len(t) - 1, 9).astype(int):
        arm = plant.link_positions(s['q'][i])
        alpha = 0.35 + 0.65 * i / max(1, len(t) - 1)
        ax.plot(arm[:, 0], arm[:, 1], '-o', color='0.35', lw=1.5, ms=3, alpha=alpha)
    ax.plot([0], [0], 'ks', ms=6)
    ax.plot(tip[0, 0], tip[0, 1], 'g^', ms=8, label=f'start t = {t[0]:g} s')
    _draw_boxes(ax, run)
    if kind == 'target':
        ax.plot(pts[0, 0], pts[0, 1], 'X', ms=11, color='tab:green', mec='k',
                label='target: the tip at q*')
    ax.set_aspect('equal')


def _draw_boxes(ax, run: Run) -> None:
    """Draw the environment's boxes (robot_sim environment.*) in the x-y projection."""
    from matplotlib.patches import Rectangle

    sim = run.parameters.get('robot_sim', {})
    centers = np.reshape(sim.get('environment.box_center') or [], (-1, 3))
    sizes = np.reshape(sim.get('environment.box_size') or [], (-1, 3))
    for k, (c, h) in enumerate(zip(centers, sizes)):
        ax.add_patch(Rectangle((c[0] - h[0], c[1] - h[1]), 2 * h[0], 2 * h[1], color='0.6',
                               alpha=0.4, lw=0, label=None if k else 'environment (box)'))


def _draw_energies(ax, run: Run, s: dict) -> None:
    """
    Draw U_k, its parts along w and in p, and U and U_k + U where there is a potential.

    Where the arm passes close to a potential's minimum q*, w = g^-1 dU is nearly 0 and turns
    within a few samples, so the split of U_k into along-w and across-w jumps there while U_k
    itself is smooth (Fig. 7's spikes): those passes are shaded.
    """
    t = s['t']
    ax.plot(t, s['kinetic'], label='kinetic $U_k$', color='k')
    ax.plot(t, s['kinetic_w'], label='kinetic along w', color='tab:blue')
    ax.plot(t, s['kinetic_p'], label=r'kinetic in p, $\frac{1}{2}\langle p,p\rangle$',
            color='tab:orange')
    if np.any(s['potential'] != 0):
        ax.plot(t, s['potential'], label='potential U', color='tab:green')
        ax.plot(t, s['total'], label='total $U_k + U$', color='tab:red', ls='--')
        et = s['energy_topic']
        if et and 'w_norm' in et:
            near = et['w_norm'] < NEAR_MINIMUM * np.nanmedian(et['w_norm'])
            for k, (a, b) in enumerate(_intervals(et['t'], near)):
                ax.axvspan(a, b, color='0.6', alpha=0.35, lw=0,
                           label=None if k else 'near q* (|w| ≈ 0): the split along/across w '
                                                'jumps, $U_k$ does not')
    for k, (start, dur) in enumerate(run.pulses()):
        ax.axvspan(start, start + dur, color='tab:red', alpha=0.2,
                   label=None if k else 'disturbance')
    p = run.parameters.get(run.controller_node, {})
    if p.get('speed.target') and p.get('speed.quantity', 'kinetic') == 'kinetic':
        ax.axhline(p['speed.target'], color='0.4', ls=':', lw=1.2,
                   label=f"speed.target (tank {p.get('speed.tank', 0):g} J)")


def _intervals(t, mask):
    """Return (start, end) times of the runs of True in mask."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(int)))
    return [(t[a], t[b - 1]) for a, b in zip(edges[::2], edges[1::2])]


def _draw_beta(ax, et: dict) -> None:
    """Draw beta and beta_0(q) (eq. 13: Theorem 2 needs beta > beta_0 along the motion)."""
    b0 = np.where(np.isfinite(et['beta0']), et['beta0'], np.nan)
    ax.plot(et['t'], et['beta'], color='tab:blue', label=r'$\beta$ in use')
    ax.plot(et['t'], b0, color='tab:purple', lw=0.9, label=r'$\beta_0(q)$, eq. (13)')
    both = np.concatenate([et['beta'], b0[np.isfinite(b0)]])
    if both.size and both.min() > 0 and both.max() > 20 * both.min():
        ax.set_yscale('log')  # beta_0 peaks where w turns fast (near q*): orders above beta
    ax.set_ylabel(r'$\beta$ [1/s]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _draw_torques(ax, s: dict) -> None:
    for i, name in enumerate(s['names']):
        ax.plot(s['t'], s['effort'][:, i], lw=0.8, label=name)


def _finish(fig, ax, xlabel, ylabel, title, path):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    # Legends beside the axes, never on the curves; bbox_inches='tight' keeps them in the file.
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title is not None:
        ax.set_title(title, fontsize=10)
    try:
        fig.savefig(path, dpi=110, bbox_inches='tight', pad_inches=0.05)
    except OSError as exc:  # a full disk: name the file (the bare error named none)
        raise OSError(f'cannot write {path}: {exc.strerror or exc}') from None
    return path
