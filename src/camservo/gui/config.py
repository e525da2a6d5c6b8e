"""Settings of the operator GUI (the `gui:` block of a deployment's YAML)."""

from __future__ import annotations

from pydantic import Field

from camservo.config import ConfigModel
from camservo.geometry import MAX_DRAWING_POINTS


class GuiConfig(ConfigModel):
    teleop_max_v_mps: float = Field(0.3, gt=0, le=1.5, description="teleop: top forward speed")
    teleop_max_omega_radps: float = Field(1.0, gt=0, le=6.0, description="teleop: top turn rate")
    # The page re-sends a held key every 100 ms; three missed refreshes and the robot stops
    # even if the key-up never arrives (a closed lid, a dropped connection).
    deadman_s: float = Field(0.3, ge=0.05, le=2.0, description="teleop: no refresh, zero")
    view_fps: float = Field(30.0, gt=0, le=60, description="live view: most frames a second")
    jpeg_quality: int = Field(80, ge=20, le=100, description="live view: JPEG quality")
    control_idle_s: float = Field(
        30.0,
        gt=0,
        le=3600,
        description="control is released after this long without a moving request",
    )
    max_points: int = Field(
        200, ge=3, le=MAX_DRAWING_POINTS, description="most points of a drawn polygon"
    )
