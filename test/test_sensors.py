"""Sensing and velocity estimation (sim.sensors, control.velocity): what the parameters say."""

import math

from conftest import FIG6_Q0, FIG6_QDOT0
import numpy as np
from passive_compensation_ros import ConstantField, PassiveController, RobotModel, simulate
from passive_compensation_ros.control.energy_mode import SampledPassiveController
from passive_compensation_ros.control.velocity import VelocityEstimator
from passive_compensation_ros.params import build
from passive_compensation_ros.sim.sensors import Sensor
import pytest


def test_sensing_off_reports_the_true_state_itself():
    """The defaults: the very arrays of the plant (so every scenario stays bit-identical)."""
    robot = build.simulated_robot({'initial.q': [0.1, 0.2], 'initial.qdot': [0.3, 0.4]})
    assert robot.sensor is not None and not robot.sensor.on
    q, qdot = robot.reported()
    assert q is robot.q and qdot is robot.qdot


def test_quantization_is_one_count_uniform(rng):
    """Positions are whole counts of d = 2 pi / counts; the error: |e| <= d/2, sd d/sqrt(12)."""
    counts = 4096
    d = 2 * math.pi / counts
    s = Sensor(2, 1000.0, encoder_counts=counts)
    q = rng.uniform(-3, 3, (20000, 2))
    qm = np.array([s.measure(x, np.zeros(2))[0] for x in q])
    assert np.allclose(qm / d, np.round(qm / d), atol=1e-9)
    err = qm - q
    assert np.abs(err).max() <= d / 2 * (1 + 1e-12)
    # 40000 draws: the sample sd of a uniform is within 1 % of d/sqrt(12) (its sd is ~0.4 %).
    assert err.std() == pytest.approx(d / math.sqrt(12), rel=0.01)


def test_noise_has_the_sigma_it_is_given():
    """Gaussian, seeded: 40000 draws give sd within 2 % and a mean within 4 sd / sqrt(N) of 0."""
    sigma, sv = 1e-3, 2e-2
    s = Sensor(2, 1000.0, position_noise=sigma, velocity_noise=sv, seed=5)
    q, v = np.array([0.3, -0.2]), np.array([1.0, 2.0])
    out = [s.measure(q, v) for _ in range(20000)]
    eq = np.array([a for a, _ in out]) - q
    ev = np.array([b for _, b in out]) - v
    for e, sd in ((eq, sigma), (ev, sv)):
        assert e.std() == pytest.approx(sd, rel=0.02)
        assert abs(e.mean()) < 4 * sd / math.sqrt(e.size)
    again = Sensor(2, 1000.0, position_noise=sigma, velocity_noise=sv, seed=5)
    assert np.array_equal(again.measure(q, v)[0], out[0][0])  # the same run every time


def test_latency_and_differenced_velocity():
    h = 1e-2
    s = Sensor(1, 1 / h, velocity='differenced', latency=2)
    qs = [np.array([0.1 * k * k]) for k in range(6)]
    out = [s.measure(q, np.zeros(1)) for q in qs]
    # Reported at k: the measurement of k - 2 (the first ones: the first measurement).
    assert [o[0][0] for o in out] == pytest.approx([0.0, 0.0, 0.0, 0.1, 0.4, 0.9])
    assert out[4][1][0] == pytest.approx((0.4 - 0.1) / h)  # differenced at k = 3
    assert Sensor(1, 100.0, velocity='none').measure(qs[1], np.zeros(1))[1] is None


def test_bad_sensor_and_estimator_settings_are_refused():
    for kwargs, text in (
        ({'velocity': 'guess'}, 'sensor.velocity'),
        ({'position_noise': -1.0}, 'sensor.position_noise'),
        ({'velocity_noise': math.nan}, 'sensor.velocity_noise'),
    ):
        with pytest.raises(ValueError, match=text):
            Sensor(2, 100.0, **kwargs)
    arm = RobotModel.two_link()
    with pytest.raises(ValueError, match='velocity.source'):
        VelocityEstimator(arm, 'kalman')
    with pytest.raises(ValueError, match='velocity.bandwidth'):
        VelocityEstimator(arm, 'observer', bandwidth=0.0)


@pytest.mark.parametrize(
    'source, kwargs, bound',
    [
        # Backward difference: the velocity h/2 ago, |qddot| h / 2 ~ 3e-3 rad/s here.
        ('difference', {}, 5e-3),
        # First-order low-pass at 50 Hz: a lag of 1/(2 pi 50) = 3.2 ms, |qddot| 3.2 ms ~ 2e-2.
        ('filter', {'cutoff_hz': 50.0}, 3e-2),
        # The observer's model is the plant's, RK4 on the same step: exact but for rounding.
        ('observer', {'bandwidth': 200.0}, 1e-10),
    ],
)
def test_each_estimator_converges_on_a_known_motion(source, kwargs, bound):
    """Free motion of the two-link arm from the Fig. 6 start, exact positions, no velocity."""
    arm = RobotModel.two_link()
    t, Q, V, _ = simulate(arm, None, FIG6_Q0, FIG6_QDOT0, 1.0, 1000.0)
    est = VelocityEstimator(arm, source, **kwargs)
    err = np.array([np.abs(est.estimate(a, q, None, np.zeros(2)) - v).max()
                    for a, q, v in zip(t, Q, V)])
    assert err[200:].max() < bound  # after 0.2 s (five filter time constants, 40 / w)


@pytest.mark.parametrize('source', ['difference', 'filter', 'observer'])
def test_the_energy_account_closes_from_measured_positions_whatever_the_velocity(source):
    """
    The account e equals U_k - U_k(0) at every sample, the law fed an estimated velocity.

    The account is tau . (q_k+1 - q_k) of the applied torque and the positions: the velocity
    enters only the law. Fig. 6's field, exact positions, 1 kHz, 2 s; U_k from the true state. The
    bound 1e-11 J is the RK4 plant's own energy error over the run (1e-13 per step).
    """
    arm = RobotModel.two_link()
    sampled = SampledPassiveController(
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), period=1e-3
    )
    est = VelocityEstimator(arm, source)
    errors = []

    class Loop:

        def command(self, t, q, qdot, applied):
            out = sampled.command(t, q, est.estimate(t, q, None, applied), applied)
            errors.append(out.energy_error)
            return out

    t, Q, V, _ = simulate(arm, Loop(), FIG6_Q0, FIG6_QDOT0, 2.0, 1000.0)
    K = np.array([arm.kinetic_energy(q, v) for q, v in zip(Q, V)])
    assert np.abs(np.array(errors) - (K[:-1] - K[0])).max() < 1e-11


@pytest.mark.parametrize('counts', [1, 2, 63])
def test_an_encoder_too_coarse_to_tell_where_the_arm_is_is_refused_before_the_run(counts):
    """1 count a turn (2 pi) was accepted: Fig. 6 then ended 96 deg off the field after 1 s."""
    with pytest.raises(ValueError, match='sensor.encoder_counts must be 0 .exact. or >= 64'):
        Sensor(2, 1000.0, encoder_counts=counts)
    assert Sensor(2, 1000.0, encoder_counts=64).step == pytest.approx(2 * math.pi / 64)
