"""Settings of the fleet stage: telling robots apart by asking them to move."""

from __future__ import annotations

from pydantic import Field, model_validator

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
    # Lower than the controller's bar (safety.min_heading_confidence): a probe watches
    # the heading change, and a heading right but unsure turns with the robot too (in
    # office_1 a turtlebot2 side-on at the room's middle was read within 6 degrees at
    # a confidence of 0.36 to 0.39).
    min_heading_confidence: float = Field(
        0.2, ge=0, le=1, description="headings at least this sure answer a probe"
    )
    margin: float = Field(
        2.0, ge=1, le=100, description="the answer must be this many times the runner-up's"
    )
    attempts: int = Field(2, ge=1, le=10, description="probes of one robot before giving up")


class SeparationConfig(ConfigModel):
    """How robots keep apart in the picture, in robot sizes between their points.

    Priority is strict, in the order the robots are listed, and a robot at its last
    corner drops below every robot still driving. A robot within yield_sizes of a robot
    above it stops; within stop_sizes it backs away, straight back along its heading,
    and the robot above stops too, until the one below has backed out of stop_sizes.
    The robot with the highest priority thus stops only while a robot below is clearing
    its way, so it always gets through unless the one below cannot back away (a wall
    behind it): then both stand, and the run ends in a fault after safety.give_up_s."""

    yield_sizes: float = Field(3.0, gt=0, le=50, description="a lower robot within this stops")
    stop_sizes: float = Field(
        1.8, gt=0, le=50, description="within this the lower backs away and the higher stops"
    )
    back_v_mps: float = Field(0.08, gt=0, le=0.5, description="the backing robot's speed")

    @model_validator(mode="after")
    def _stop_within_yield(self) -> SeparationConfig:
        if self.stop_sizes >= self.yield_sizes:
            raise ValueError(
                f"stop_sizes ({self.stop_sizes:g}) must be below yield_sizes ({self.yield_sizes:g})"
            )
        return self


class FleetConfig(ConfigModel):
    """Several robots driven at once (camservo.fleet.run)."""

    identify: IdentifyConfig = IdentifyConfig()
    separation: SeparationConfig = SeparationConfig()
    lost_s: float = Field(
        1.0,
        gt=0,
        le=30,
        description="a robot whose track is unseen this long is no longer identified",
    )
    identify_rounds: int = Field(
        3,
        ge=1,
        le=100,
        description="rounds of probes that leave a robot unidentified before the run ends",
    )
    touch_iou: float = Field(
        0.0,
        ge=0,
        lt=1,
        description="two robots whose boxes overlap by more than this IoU are not told apart",
    )
