"""Settings of the fleet stage: telling robots apart by asking them to move."""

from __future__ import annotations

from pydantic import Field

from camservo.config import ConfigModel


class IdentifyConfig(ConfigModel):
    """The probe each robot in turn is given: a turn on the spot, one way and back, while
    every other robot is held still; and how clearly a track must answer it."""

    turn_rad: float = Field(
        0.8, gt=0, le=3.2, description="how far it turns each way, radians (0.8: 46 degrees)"
    )
    omega_radps: float = Field(0.8, gt=0, le=3.0, description="how fast it turns")
    settle_s: float = Field(
        0.6, gt=0, le=10, description="held still before (the reference) and after the turn"
    )
    box_change: float = Field(
        0.15,
        gt=0,
        le=2,
        description="a box that moves or changes shape by this many robot sizes answers",
    )
    # Seen from afar a turn shows foreshortened: in office_1 a robot by the far wall that
    # turned 0.8 rad turned 0.24 rad in the picture, in a quarter of the frames at least
    # (tests/fleet); a still robot's heading jitters by a few degrees.
    heading_change_rad: float = Field(
        0.12, gt=0, le=3.2, description="a heading that turns by this much answers"
    )
    margin: float = Field(
        2.0, ge=1, le=100, description="the answer must be this many times the runner-up's"
    )
    attempts: int = Field(2, ge=1, le=10, description="probes of one robot before giving up")
