"""The robot's motion: a unicycle with velocity lag, limits and slip, as a pure function.

Command latency lives in CommandQueue: a command sent at t takes effect at t + latency.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class UnicycleState:
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0
    omega_radps: float = 0.0


@dataclass(frozen=True)
class MotionParams:
    max_v_mps: float = 0.7
    max_omega_radps: float = 3.0
    max_accel_mps2: float = 1.0
    max_alpha_radps2: float = 6.0
    lag_tau_s: float = 0.12
    slip_std: float = 0.03


def _approach(current: float, target: float, dt_s: float, tau_s: float, max_rate: float) -> float:
    """First-order lag towards target, with the change per step capped by max_rate * dt."""
    gain = 1.0 - math.exp(-dt_s / tau_s) if tau_s > 0 else 1.0
    step = (target - current) * gain
    cap = max_rate * dt_s
    return current + max(-cap, min(cap, step))


def step_unicycle(
    state: UnicycleState,
    cmd_v_mps: float,
    cmd_omega_radps: float,
    dt_s: float,
    params: MotionParams,
    slip: tuple[float, float] = (0.0, 0.0),
) -> UnicycleState:
    """Advance the unicycle by dt_s under one command.

    slip: standard-normal draws; the ground displacement differs from the wheels' speed
    by slip_std times them (a wheel that slips moves the robot less or more than commanded).
    """
    target_v = max(-params.max_v_mps, min(params.max_v_mps, cmd_v_mps))
    target_w = max(-params.max_omega_radps, min(params.max_omega_radps, cmd_omega_radps))
    v = _approach(state.v_mps, target_v, dt_s, params.lag_tau_s, params.max_accel_mps2)
    w = _approach(state.omega_radps, target_w, dt_s, params.lag_tau_s, params.max_alpha_radps2)
    ground_v = v * (1.0 + params.slip_std * slip[0])
    ground_w = w * (1.0 + params.slip_std * slip[1])
    yaw = state.yaw_rad
    if abs(ground_w) > 1e-9:
        # Exact integration of a constant-twist arc.
        dx = ground_v / ground_w * (math.sin(yaw + ground_w * dt_s) - math.sin(yaw))
        dy = -ground_v / ground_w * (math.cos(yaw + ground_w * dt_s) - math.cos(yaw))
    else:
        dx, dy = ground_v * dt_s * math.cos(yaw), ground_v * dt_s * math.sin(yaw)
    new_yaw = math.remainder(yaw + ground_w * dt_s, 2.0 * math.pi)
    return replace(
        state, x_m=state.x_m + dx, y_m=state.y_m + dy, yaw_rad=new_yaw, v_mps=v, omega_radps=w
    )


class CommandQueue:
    """Commands stamped with the time they take effect; the latest due one applies."""

    def __init__(self, latency_s: float) -> None:
        self.latency_s = latency_s
        self._times_s: list[float] = []
        self._commands: list[tuple[float, float]] = []
        self._active: tuple[float, float] = (0.0, 0.0)

    def push(self, t_s: float, v_mps: float, omega_radps: float) -> None:
        due = t_s + self.latency_s
        i = bisect.bisect_right(self._times_s, due)
        self._times_s.insert(i, due)
        self._commands.insert(i, (v_mps, omega_radps))

    def active_at(self, t_s: float) -> tuple[float, float]:
        """The command in force at t_s; older ones are dropped."""
        while self._times_s and self._times_s[0] <= t_s + 1e-12:
            self._times_s.pop(0)
            self._active = self._commands.pop(0)
        return self._active


class SlipProcess:
    """Slip that wanders slowly (an Ornstein-Uhlenbeck process of unit variance).

    Real slip depends on the floor under the wheels and lasts: independent draws each
    substep would average away within a second and make open-loop turns perfectly
    repeatable, which no real robot is.
    """

    def __init__(self, rng: np.random.Generator, correlation_s: float = 2.0) -> None:
        self.rng = rng
        self.correlation_s = correlation_s
        self.value = rng.standard_normal(2)

    def step(self, dt_s: float) -> tuple[float, float]:
        decay = math.exp(-dt_s / self.correlation_s)
        self.value = decay * self.value + math.sqrt(1.0 - decay**2) * self.rng.standard_normal(2)
        return float(self.value[0]), float(self.value[1])
