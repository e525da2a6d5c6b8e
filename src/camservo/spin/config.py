"""Settings of the spin procedure and of labelling its frames."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class SpinConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    places: int = Field(5, ge=2, le=20, description="spin places spread over the view")
    turns: int = Field(3, ge=1, le=10, description="full turns at each place")
    omega_radps: float = Field(1.5, gt=0.1, le=5.0, description="commanded turn rate")
    drive_v_mps: float = Field(0.4, gt=0, le=1.5, description="speed between places")
    settle_s: float = Field(0.6, ge=0, le=5, description="standstill before and after a spin")
    operator_noise_px: float = Field(
        2.0, ge=0, le=20, description="simulated operator: std of each box edge"
    )
    interpolation: Literal["linear", "motion"] = "motion"
