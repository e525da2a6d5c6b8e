"""The open-loop rotation model that geofenced wandering turns with, from the spins.

Between a spin's first and last annotated frame the robot turned exactly `turns` full
turns at the commanded rate, spin-up and spin-down included; so the time per radian at
that rate is (t_last - t_first) / (turns * 2 pi), and the spins' spread says how far an
open-loop turn can be trusted.
"""

from __future__ import annotations

import math

import numpy as np

from camservo.errors import CamservoError
from camservo.spin.schema import RotationCalibration, SpinAnnotations


def calibrate_rotation(
    annotations: SpinAnnotations, times_s: np.ndarray, commanded_omega_radps: float, turns: int
) -> RotationCalibration:
    """The turn model; CamservoError naming the spin whose frames cannot give one."""
    if not (math.isfinite(commanded_omega_radps) and commanded_omega_radps > 0):
        raise CamservoError(
            f"turn model: the commanded rate must be a positive number, got {commanded_omega_radps}"
        )
    if not (isinstance(turns, int) and turns >= 1):
        raise CamservoError(f"turn model: turns must be a whole number >= 1, got {turns!r}")
    per_spin = []
    for k, spin in enumerate(annotations.spins):
        t_first, t_last = float(times_s[spin.first_frame]), float(times_s[spin.last_frame])
        duration_s = t_last - t_first
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise CamservoError(
                f"turn model: spin {k} (frames {spin.first_frame} to {spin.last_frame}) is "
                f"stamped {t_first:.9g} s to {t_last:.9g} s, no time to have turned in"
            )
        per_spin.append(duration_s / (turns * 2.0 * math.pi))
    s_per_rad = float(np.mean(per_spin))
    return RotationCalibration(
        commanded_omega_radps=commanded_omega_radps,
        s_per_rad=s_per_rad,
        s_per_rad_std=float(np.std(per_spin, ddof=1)) if len(per_spin) > 1 else 0.0,
        effective_omega_radps=1.0 / s_per_rad,
        per_spin_s_per_rad=per_spin,
    )
