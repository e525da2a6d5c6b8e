"""Settings of the fleet stage: telling robots apart by asking them to move."""

from __future__ import annotations

from pydantic import Field, model_validator

from camservo.config import ConfigModel


class IdentifyConfig(ConfigModel):
    """The probe each robot in turn is given: a short turn on the spot while every other
    robot is held still, watched while it holds; and how clearly a track must answer it.

    A probe does not turn back: the robot's task turns it where it needs. The second
    probe of one robot turns the other way, back to where it faced. A probe lasts
    settle_s + turn_rad / omega_radps + watch_s (1.37 s by default)."""

    # 0.6 rad at 1 rad/s left 2 of 30 robots in benchmarks.multi_robot unidentified (near
    # the camera, their headings turned too little in the picture or too unsurely);
    # 0.8 rad at 1.2 rad/s, in the same time, answered for all of them.
    turn_rad: float = Field(
        0.8, gt=0, le=3.2, description="how far it turns, radians (0.8: 46 degrees)"
    )
    omega_radps: float = Field(1.2, gt=0, le=3.0, description="how fast it turns")
    settle_s: float = Field(
        0.3, gt=0, le=10, description="held still before the turn: the reference"
    )
    watch_s: float = Field(0.4, gt=0, le=10, description="held still after the turn, watched")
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

    Priority is strict, in the order the robots are listed, and a robot done with its
    task drops below every robot still at work. A robot within yield_sizes of a robot
    above it stops; within stop_sizes it backs away, straight back along its heading,
    and the robot above stops too, until the one below has backed out of stop_sizes.
    The robot with the highest priority thus stops only while a robot below is clearing
    its way, so it always gets through unless the one below cannot back away (a wall
    behind it): then both stand, and the run ends in a fault after safety.give_up_s.
    A box that no robot of the run owns (a robot that is not driven, one whose identity
    is lost, someone else's) ranks above every robot: they keep clear of it as of a
    robot above them, and a path that runs through it stops there until it moves.

    A wandering robot (camservo.fleet.tasks.WanderTask) turns away from a robot it
    drives toward within keep_sizes, and where the rule asks it to stand or back it
    turns away and drives off instead: it only ever moves away from the other. Between
    two wanderers the distances are wander_yield_sizes and wander_stop_sizes."""

    yield_sizes: float = Field(3.0, gt=0, le=50, description="a lower robot within this stops")
    stop_sizes: float = Field(
        1.8, gt=0, le=50, description="within this the lower backs away and the higher stops"
    )
    back_v_mps: float = Field(0.08, gt=0, le=0.5, description="the backing robot's speed")
    # Two wanderers only ever move away from each other, so they may come nearer than a
    # robot on its path may to another. Robot sizes in the picture are squeezed along
    # its depth: in office_1 one size is 0.47 m across the picture and 0.9 m along it, and
    # the whole drive area is 4.5 by 3 sizes, too small for three robots 3 sizes apart.
    wander_yield_sizes: float = Field(
        2.0, gt=0, le=50, description="yield_sizes between two wandering robots"
    )
    wander_stop_sizes: float = Field(
        1.2, gt=0, le=50, description="stop_sizes between two wandering robots"
    )
    # Beyond wander_yield_sizes, so that a wandering robot turns away before a robot
    # below it has to give way to it.
    keep_sizes: float = Field(
        2.5,
        gt=0,
        le=50,
        description="a wandering robot driving toward another within this turns away from it",
    )

    @model_validator(mode="after")
    def _stop_within_yield(self) -> SeparationConfig:
        for stop, within, names in (
            (self.stop_sizes, self.yield_sizes, ("stop_sizes", "yield_sizes")),
            (
                self.wander_stop_sizes,
                self.wander_yield_sizes,
                ("wander_stop_sizes", "wander_yield_sizes"),
            ),
        ):
            if stop >= within:
                raise ValueError(f"{names[0]} ({stop:g}) must be below {names[1]} ({within:g})")
        if self.keep_sizes <= self.wander_yield_sizes:
            raise ValueError(
                f"keep_sizes ({self.keep_sizes:g}) must be above wander_yield_sizes "
                f"({self.wander_yield_sizes:g})"
            )
        return self

    def sizes(self, both_wander: bool) -> tuple[float, float]:
        """(yield, stop) sizes between two robots."""
        if both_wander:
            return self.wander_yield_sizes, self.wander_stop_sizes
        return self.yield_sizes, self.stop_sizes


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
    camera_fps: float = Field(
        30.0,
        gt=0,
        le=240,
        description="a real camera's frame rate: the tracker counts a lost track's time in "
        "frames (the simulator's is its own)",
    )
    touch_iou: float = Field(
        0.0,
        ge=0,
        lt=1,
        description="two robots whose boxes overlap by more than this IoU are not told apart",
    )
