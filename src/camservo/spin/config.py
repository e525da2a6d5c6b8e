"""Settings of the spin procedure and of labelling its frames."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from camservo.config import ConfigModel
from camservo.spin.schema import MAX_OMEGA_RADPS, MAX_TURNS


class SpinConfig(ConfigModel):
    places: int = Field(5, ge=2, le=20, description="spin places spread over the view")
    turns: int = Field(
        3, ge=1, le=MAX_TURNS, description="full turns at each place; 10 take most of a minute"
    )
    omega_radps: float = Field(
        1.5, gt=0.1, le=MAX_OMEGA_RADPS, description="commanded turn rate; faster, the frames blur"
    )
    drive_v_mps: float = Field(
        0.4, gt=0, le=1.5, description="speed between places; 1.5 is past any indoor robot"
    )
    settle_s: float = Field(0.6, ge=0, le=5, description="standstill before and after a spin")
    operator_noise_px: float = Field(
        2.0, ge=0, le=20, description="simulated operator: std of each box edge"
    )
    interpolation: Literal["linear", "motion"] = "motion"
