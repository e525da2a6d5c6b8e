"""The open-loop rotation model that geofenced wandering turns with, from the spins.

Between a spin's first and last annotated frame the robot turned exactly `turns` full
turns at the commanded rate, spin-up and spin-down included; so the time per radian at
that rate is (t_last - t_first) / (turns * 2 pi), and the spins' spread says how far an
open-loop turn can be trusted.
"""

from __future__ import annotations

import math

import numpy as np

from camservo.spin.schema import RotationCalibration, SpinAnnotations


def calibrate_rotation(
    annotations: SpinAnnotations, times_s: np.ndarray, commanded_omega_radps: float, turns: int
) -> RotationCalibration:
    per_spin = []
    for spin in annotations.spins:
        duration_s = float(times_s[spin.last_frame] - times_s[spin.first_frame])
        per_spin.append(duration_s / (turns * 2.0 * math.pi))
    s_per_rad = float(np.mean(per_spin))
    return RotationCalibration(
        commanded_omega_radps=commanded_omega_radps,
        s_per_rad=s_per_rad,
        s_per_rad_std=float(np.std(per_spin, ddof=1)) if len(per_spin) > 1 else 0.0,
        effective_omega_radps=1.0 / s_per_rad,
        per_spin_s_per_rad=per_spin,
    )
