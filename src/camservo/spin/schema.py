"""The files of the spin step, as versioned, validated schemas.

annotations.json is what a person writes (or the GUI, or the simulated operator): for
every spin, its first and last frame index in the spin recording and a box on each, and
any boxes drawn on frames in between (`more_boxes`, asked for where the labels of a spin
looked unreliable).

    {"schema": "camservo.spin_annotations", "version": 1, "image_wh": [640, 480],
     "spins": [{"first_frame": 120, "last_frame": 498,
                "first_box_xyxy_px": [301.0, 140.5, 350.0, 229.0],
                "last_box_xyxy_px": [302.0, 141.0, 349.5, 228.0]}, ...]}

Frame indexes count the recording's frames from 0; boxes are (u1, v1, u2, v2) pixels.
Every number in these files is finite: a NaN rate or stamp would reach rotation.json.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

BoxXyxy = tuple[float, float, float, float]
SPINS_FILE = "spins.json"  # the SpinSession, inside the spin recording's folder
MAX_TURNS = 10  # full turns per spin place (SpinConfig.turns)
MAX_OMEGA_RADPS = 5.0  # the spin's commanded rate (SpinConfig.omega_radps)
# A drawn box narrower than this is a click, not a robot: its interpolated boxes would
# teach the detector nothing (and 90 frames of 1e-9 px boxes are 90 bad labels).
MIN_BOX_PX = 2.0
# 16384 px a side is past any camera here; it bounds what a file can claim.
ImageSide = Annotated[int, Field(gt=0, le=16384)]
ImageWh = tuple[ImageSide, ImageSide]


class _Schema(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False
    )


def check_box(
    name: str, box: BoxXyxy, image_wh: tuple[int, int], min_side_px: float = MIN_BOX_PX
) -> None:
    u1, v1, u2, v2 = box
    if not all(math.isfinite(x) for x in box):
        raise ValueError(f"{name} has a value that is not a finite number: {list(box)}")
    if not (u1 < u2 and v1 < v2):
        raise ValueError(f"{name} needs u1 < u2 and v1 < v2, got {list(box)}")
    if u2 - u1 < min_side_px or v2 - v1 < min_side_px:
        raise ValueError(
            f"{name} {list(box)} is {u2 - u1:g}x{v2 - v1:g} px; a box needs at least "
            f"{min_side_px:g} px a side"
        )
    w, h = image_wh
    if u1 < 0 or v1 < 0 or u2 > w or v2 > h:
        raise ValueError(f"{name} {list(box)} lies outside the {w}x{h} image")


class SpinSpan(_Schema):
    """One spin in the recording, as the spin procedure commanded it."""

    first_frame: int = Field(ge=0)
    last_frame: int = Field(ge=0)
    t_first_s: float = Field(ge=0)
    t_last_s: float = Field(ge=0)


class SpinSession(_Schema):
    """spins.json, written by the spin procedure inside its recording."""

    schema_name: Literal["camservo.spins"] = Field("camservo.spins", alias="schema")
    version: Literal[1] = 1
    image_wh: ImageWh
    commanded_omega_radps: float = Field(gt=0, le=MAX_OMEGA_RADPS)
    turns: int = Field(ge=1, le=MAX_TURNS)
    spins: list[SpinSpan]

    @model_validator(mode="after")
    def _check(self) -> SpinSession:
        previous: SpinSpan | None = None
        for i, spin in enumerate(self.spins):
            if spin.last_frame <= spin.first_frame or spin.t_last_s <= spin.t_first_s:
                raise ValueError(
                    f"spin {i} ends (frame {spin.last_frame}, {spin.t_last_s:g} s) no later "
                    f"than it starts (frame {spin.first_frame}, {spin.t_first_s:g} s)"
                )
            if previous is not None and (
                spin.first_frame <= previous.last_frame or spin.t_first_s <= previous.t_last_s
            ):
                raise ValueError(f"spin {i} starts before spin {i - 1} ends")
            previous = spin
        return self


class DrawnBox(_Schema):
    """A box drawn on one frame inside a spin."""

    frame: int = Field(ge=0)
    box_xyxy_px: BoxXyxy


class SpinAnnotation(_Schema):
    first_frame: int = Field(ge=0)
    last_frame: int = Field(ge=0)
    first_box_xyxy_px: BoxXyxy
    last_box_xyxy_px: BoxXyxy
    # Drawn when the spin's labels looked unreliable (camservo label spins asks for one
    # in the middle of the spin): the labels pass through them too.
    more_boxes: list[DrawnBox] = Field(default_factory=list, max_length=64)

    def drawn(self) -> list[tuple[int, BoxXyxy]]:
        """Every drawn box as (frame, box), in frame order."""
        inner = sorted((b.frame, b.box_xyxy_px) for b in self.more_boxes)
        return [
            (self.first_frame, self.first_box_xyxy_px),
            *inner,
            (self.last_frame, self.last_box_xyxy_px),
        ]


class SpinAnnotations(_Schema):
    schema_name: Literal["camservo.spin_annotations"] = Field(
        "camservo.spin_annotations", alias="schema"
    )
    version: Literal[1] = 1
    image_wh: ImageWh
    spins: list[SpinAnnotation] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> SpinAnnotations:
        previous_last = -1
        for i, spin in enumerate(self.spins):
            if spin.last_frame <= spin.first_frame + 1:
                raise ValueError(
                    f"spin {i} has no frames between first_frame {spin.first_frame} "
                    f"and last_frame {spin.last_frame}"
                )
            if spin.first_frame <= previous_last:
                raise ValueError(f"spin {i} starts before spin {i - 1} ends")
            previous_last = spin.last_frame
            check_box(f"spin {i} first_box_xyxy_px", spin.first_box_xyxy_px, self.image_wh)
            check_box(f"spin {i} last_box_xyxy_px", spin.last_box_xyxy_px, self.image_wh)
            frames = [b.frame for b in spin.more_boxes]
            for b in spin.more_boxes:
                if not spin.first_frame < b.frame < spin.last_frame:
                    raise ValueError(
                        f"spin {i}: a box drawn on frame {b.frame} lies outside the spin "
                        f"(frames {spin.first_frame} to {spin.last_frame})"
                    )
                check_box(f"spin {i} box on frame {b.frame}", b.box_xyxy_px, self.image_wh)
            if len(set(frames)) != len(frames):
                raise ValueError(f"spin {i} has two boxes drawn on one frame")
        return self


class LabelledFrame(_Schema):
    frame: int = Field(ge=0)
    spin: int = Field(ge=0)
    box_xyxy_px: BoxXyxy


class WantedBox(_Schema):
    """A frame of a spin whose labels the label step did not trust: one more box drawn
    there (the spin's more_boxes) lets it label the spin again through it."""

    spin: int = Field(ge=0, description="the spin's place in annotations.json")
    frame: int = Field(ge=0)


class SpinLabels(_Schema):
    """labels.json: a box for every frame of every spin, and how it was made.

    The detector's dataset crops the picture around each box: a box that is not a box on
    the picture (inverted, off it) is refused here, by frame, not deep in the crops."""

    schema_name: Literal["camservo.spin_labels"] = Field("camservo.spin_labels", alias="schema")
    version: Literal[1] = 1
    method: str
    image_wh: ImageWh
    frames: list[LabelledFrame] = Field(min_length=1)
    wanted_boxes: list[WantedBox] = Field(
        default_factory=list,
        description="where one more drawn box would help (the operator's page goes there)",
    )

    @model_validator(mode="after")
    def _check(self) -> SpinLabels:
        for f in self.frames:
            # Any size: a refined box may be thinner than a drawn one may.
            check_box(f"frame {f.frame} box_xyxy_px", f.box_xyxy_px, self.image_wh, 0.0)
        return self


class RotationCalibration(_Schema):
    """The open-loop turn model: how long the robot takes per radian at the commanded rate."""

    schema_name: Literal["camservo.rotation"] = Field("camservo.rotation", alias="schema")
    version: Literal[1] = 1
    commanded_omega_radps: float = Field(gt=0)
    s_per_rad: float = Field(gt=0)
    s_per_rad_std: float = Field(ge=0)
    effective_omega_radps: float = Field(gt=0)
    per_spin_s_per_rad: list[Annotated[float, Field(gt=0)]] = Field(min_length=1)
