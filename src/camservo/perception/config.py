"""Settings of the perception stage that more than one step uses."""

from __future__ import annotations

from pydantic import Field, model_validator

from camservo.config import ConfigModel


class TrackerConfig(ConfigModel):
    """ByteTrack's settings (camservo.perception.robot_tracks), in camservo's units: the
    time a lost track is kept is seconds, not frames, so it holds at any frame rate."""

    high_score: float = Field(
        0.25, gt=0, lt=1, description="boxes at or above this are matched first"
    )
    low_score: float = Field(
        0.1, gt=0, lt=1, description="boxes between this and high_score are matched second"
    )
    new_track_score: float = Field(
        0.25, gt=0, lt=1, description="an unmatched box at or above this starts a track"
    )
    lost_s: float = Field(
        3.0, gt=0, le=60, description="a track unseen this long is dropped; its robot is lost"
    )
    match_cost: float = Field(
        0.8, gt=0, le=1, description="1 - IoU (score-weighted) above which a box is no match"
    )
    fuse_score: bool = Field(True, description="weigh the IoU by the box's score")

    @model_validator(mode="after")
    def _low_below_high(self) -> TrackerConfig:
        if self.low_score >= self.high_score:
            raise ValueError(
                f"low_score ({self.low_score:g}) must be below high_score ({self.high_score:g})"
            )
        return self
