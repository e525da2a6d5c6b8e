"""What the wander tests share: a turn model as the spins would have measured it."""

from camservo.spin.schema import RotationCalibration

ROTATION = RotationCalibration(
    commanded_omega_radps=1.5,
    s_per_rad=0.70,
    s_per_rad_std=0.01,
    effective_omega_radps=1 / 0.70,
    per_spin_s_per_rad=[0.70],
)
