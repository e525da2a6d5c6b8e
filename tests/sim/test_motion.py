import math

import pytest

from camservo.sim.motion import CommandQueue, MotionParams, UnicycleState, step_unicycle

NO_LAG = MotionParams(lag_tau_s=0.0, max_accel_mps2=1e9, max_alpha_radps2=1e9, slip_std=0.0)


def run(state, v, w, seconds, params, dt=0.01):
    for _ in range(round(seconds / dt)):
        state = step_unicycle(state, v, w, dt, params)
    return state


def test_straight_line_without_lag_moves_v_times_t():
    s = run(UnicycleState(0, 0, math.pi / 2), 0.5, 0.0, 2.0, NO_LAG)
    assert (s.x_m, s.y_m) == pytest.approx((0.0, 1.0), abs=1e-9)


def test_full_circle_returns_to_start():
    # v / omega = radius 0.5 m; one turn takes 2*pi / omega seconds.
    s = run(UnicycleState(1, 1, 0), 0.5, 1.0, 2 * math.pi, NO_LAG, dt=2 * math.pi / 1000)
    assert (s.x_m, s.y_m) == pytest.approx((1.0, 1.0), abs=1e-6)


def test_first_order_lag_reaches_63_percent_after_tau():
    params = MotionParams(lag_tau_s=0.2, max_accel_mps2=1e9, slip_std=0.0)
    s = run(UnicycleState(0, 0, 0), 0.5, 0.0, 0.2, params, dt=0.001)
    assert s.v_mps == pytest.approx(0.5 * (1 - math.exp(-1)), rel=1e-3)


def test_acceleration_limit_caps_speed_change():
    params = MotionParams(lag_tau_s=0.0, max_accel_mps2=0.5, slip_std=0.0)
    s = run(UnicycleState(0, 0, 0), 0.7, 0.0, 0.4, params)
    assert s.v_mps == pytest.approx(0.2, abs=1e-9)


def test_speed_limits_clip_commands():
    s = run(UnicycleState(0, 0, 0), 5.0, 50.0, 1.0, NO_LAG)
    assert s.v_mps == pytest.approx(NO_LAG.max_v_mps)
    assert s.omega_radps == pytest.approx(NO_LAG.max_omega_radps)


def test_slip_changes_ground_motion_not_wheel_speed():
    params = MotionParams(lag_tau_s=0.0, max_accel_mps2=1e9, slip_std=0.1)
    s = step_unicycle(UnicycleState(0, 0, 0, 0.5, 0.0), 0.5, 0.0, 1.0, params, slip=(1.0, 0.0))
    assert s.x_m == pytest.approx(0.55)
    assert s.v_mps == pytest.approx(0.5)


def test_command_queue_applies_latency():
    q = CommandQueue(latency_s=0.1)
    q.push(0.0, 0.3, 0.0)
    assert q.active_at(0.05) == (0.0, 0.0)
    assert q.active_at(0.1) == (0.3, 0.0)
    q.push(0.2, 0.0, 1.0)
    assert q.active_at(0.25) == (0.3, 0.0)
    assert q.active_at(0.31) == (0.0, 1.0)


def test_slip_process_is_slow_and_of_unit_variance():
    import numpy as np

    from camservo.sim.motion import SlipProcess

    slip = SlipProcess(np.random.default_rng(0), correlation_s=2.0)
    draws = np.array([slip.step(0.01) for _ in range(100_000)])[:, 0]
    assert np.std(draws) == pytest.approx(1.0, abs=0.15)
    lag = round(0.5 / 0.01)
    assert np.corrcoef(draws[:-lag], draws[lag:])[0, 1] == pytest.approx(math.exp(-0.25), abs=0.05)
