"""Settings of the detector's dataset and training."""

from __future__ import annotations

import math
import re

from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.config import Seed

MODEL_NAME = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"
ONE_CLASS = ("robot",)  # one robot model: the class says only "a robot"


class DetectorTrainConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    model: str = Field(
        "base",
        description="base (the detector camservo ships, trained on the simulator's robots "
        "and rooms), lite0 (EfficientNet-Lite0's ImageNet features under a YOLOv8n neck and "
        "head), an Ultralytics model yaml (random weights) or a .pt weights file",
    )
    crop_px: int | None = Field(
        None,
        ge=64,
        le=1280,
        description="training crops, at full camera resolution, so the model sees the robot "
        "at the scale it will detect it; None: CROP_ROBOT_SIZES times the drawn boxes' size",
    )
    crops_per_frame: int = Field(1, ge=1, le=8)
    background_crops: float = Field(
        0.15, ge=0, le=1, description="share of extra crops without the robot"
    )
    frame_stride: int = Field(
        2, ge=1, le=100, description="use every n-th interpolated frame (drawn frames: all)"
    )
    # A spin turns a few times; past a frame every 15 degrees or so (72 a 3-turn spin) its
    # frames are near copies of each other, and a faster camera would only make the
    # training longer (docs/results/detector.md).
    max_frames_per_spin: int = Field(
        72,
        ge=0,
        le=100_000,
        description="of each spin (or video stretch), at most this many interpolated "
        "frames after frame_stride, spread evenly (0: no limit)",
    )
    val_spins: int = Field(1, ge=1, description="spins (or video stretches) held out")
    val_share: float = Field(
        0.2, gt=0, lt=1, description="a folder of pictures: the share held out, one at least"
    )
    # Training is counted in gradient steps: on a few dozen pictures an epoch is one or two
    # steps, on five spins about thirty. From random weights 20 epochs of five spins' 160 px
    # crops (about 950 steps then) met the detector's bars (docs/results/detector.md); from
    # the base detector the spins' validation mAP50 is 0.99 after one epoch, and ten real
    # pictures' 0.98 after about 260 steps (docs/results/footage.md).
    steps: int = Field(500, ge=1, le=100_000, description="gradient steps at most")
    patience_steps: int = Field(
        200, ge=1, description="stop when validation has not improved for this many steps"
    )
    # Ultralytics' patience watches its fitness, mostly mAP50-95, which climbs for many
    # epochs after the robot is found. From the base detector the spins' validation mAP50
    # is 0.99 after one epoch; on ten real pictures it rose for 8 epochs (300 steps).
    # From random weights it lies near 0 for epochs, so no plateau counts under
    # min_val_map50.
    map50_patience_steps: int = Field(
        40,
        ge=0,
        description="also stop when validation mAP50, once at min_val_map50 or more, has "
        "not risen by map50_min_delta for this many steps (0: off)",
    )
    map50_min_delta: float = Field(0.005, ge=0, lt=1)
    # A detector that learned from crops around robots has seen little of the picture away
    # from them (a lens' dark corners, the floor, people) and takes some of it for robots.
    # On ten real pictures, crops around the boxes it put there itself raised precision at
    # the same recall from 0.70 to 0.85 (docs/results/footage.md).
    hard_negative_steps: int = Field(
        200,
        ge=0,
        le=100_000,
        description="the last of the steps also train on crops around the boxes the detector "
        "puts on its own training pictures away from any robot, when one of them scores conf "
        "or more; 0, steps no more than this, or epochs set: none",
    )
    hard_negative_min_recall_share: float = Field(
        0.8,
        ge=0,
        le=1,
        description="the hard-negative round's weights are kept where, searching the "
        "held-out pictures whole, they find at least this share of the robots the first "
        "round's find",
    )
    # In the workshop demo the round at Ultralytics' own rate found no robot in a whole
    # picture; at a quarter of it (AdamW's 0.002 there) it kept the robot and took the
    # false boxes on 81 spin pictures from 1094 to 1 (docs/results/detector.md).
    hard_negative_retry_lr: float = Field(
        0.0005,
        ge=0,
        lt=1,
        description="a hard-negative round whose weights lost the robot is tried again "
        "from the first round's weights with AdamW at this rate (0: not tried again)",
    )
    hard_negative_score: float = Field(
        0.05, gt=0, lt=1, description="a box scored this or more away from any robot is mined"
    )
    epochs: int | None = Field(
        None, ge=1, le=1000, description="train this many epochs instead of counting steps"
    )
    patience: int | None = Field(
        None, ge=1, description="patience in epochs instead of patience_steps"
    )
    min_epoch_crops: int = Field(
        256, ge=1, le=100_000, description="few pictures: more random crops of each, to this"
    )
    warmup_epochs: float = Field(3.0, ge=0, le=100, description="Ultralytics' warm-up")
    batch: int = Field(16, ge=1, le=256)
    seed: Seed = 0
    infer_imgsz: int = Field(640, ge=64, le=2048, description="inference on the whole frame")
    search_max_px: int = Field(
        640,
        ge=64,
        le=4096,
        description="the whole-frame search shrinks a larger frame to this long side "
        "(the window stays at full resolution)",
    )
    window_px: int | None = Field(
        None,
        ge=64,
        le=1024,
        description="while tracking, search this square around the last box; None: "
        "WINDOW_ROBOT_SIZES times the drawn boxes' size",
    )
    # In the 45-minute wanders false boxes scored under 0.6 in 99 % of frames and the robot
    # over 0.6 in 94.5 to 100 % (the workshop the least; benchmarks/detector_scores.py).
    window_sure_score: float = Field(
        0.6, ge=0, lt=1, description="a window whose best box scores less: search the frame"
    )
    min_val_map50: float = Field(
        0.5, ge=0, le=1, description="a detector that validates below this fails the step"
    )
    conf: float = Field(0.25, gt=0, lt=1)
    iou: float = Field(0.5, gt=0, lt=1)
    # Several robot models in one picture (camservo.fleet): each model spins in its own
    # deployment, and this detector learns them all, a class each, so each robot's box
    # says its model and its own model's heading network serves it.
    robot_model: str = Field(
        "",
        max_length=64,
        pattern=rf"^$|^{MODEL_NAME}$",
        description="the model of this deployment's robot: its class where other_models "
        "lists others",
    )
    other_models: dict[str, str] = Field(
        {},
        max_length=7,
        description="other robot models: model -> the deployment folder of its spins "
        "(relative: to this one); each is a class of its own",
    )

    @model_validator(mode="after")
    def _models(self) -> DetectorTrainConfig:
        if self.other_models and not self.robot_model:
            raise ValueError(
                "robot_model: name this deployment's robot model, other_models lists others"
            )
        if self.robot_model in self.other_models:
            raise ValueError(f"other_models: {self.robot_model!r} is this deployment's own model")
        for model in self.other_models:
            if not re.fullmatch(MODEL_NAME, model):
                raise ValueError(
                    f"other_models: {model!r} is not a model name (letters, digits, _ . -)"
                )
        return self

    def hard_negative_round(self) -> bool:
        """Whether the training ends with a round on hard negatives."""
        return self.epochs is None and 0 < self.hard_negative_steps < self.steps

    def class_names(self) -> tuple[str, ...]:
        """The detector's classes: one robot, or this robot's model, then the others'."""
        if not self.other_models:
            return ONE_CLASS
        return (self.robot_model, *self.other_models)


# A smoke run's detector at 320x240 (`camservo demo --profile tiny`, the benchmarks' tiny
# profile): from the base detector, 3 epochs of 64 px crops from two one-turn spins (a
# third validates): mAP50 0.995 on the tiny benchmark's test recording in 25 s of
# training. From random weights it took 40 epochs (91 s) to find the robot at all. The
# low threshold still gives the steps after it a box where it is unsure.
SMOKE_DETECTOR = {
    "epochs": 3,
    # One-epoch test runs of it validate near 0: the steps after it are what smoke-tests.
    "min_val_map50": 0.0,
    "frame_stride": 1,
    "batch": 8,
    "crop_px": 64,
    "infer_imgsz": 320,
    "window_px": 128,
    "conf": 0.001,
}


# The built-in robot's boxes are about 79 px on their long side at 640x480 (the demo's
# spins), where 160 px crops and a 224 px window served (docs/results/detector.md): sizes
# in proportion to the drawn boxes keep that context for a robot of any size, rounded up
# to the network's stride of 32.
CROP_ROBOT_SIZES = 2.0
WINDOW_ROBOT_SIZES = 2.8


def robot_sized_px(robot_px: float, robot_sizes: float, lo: int = 64, hi: int = 1024) -> int:
    return int(min(hi, max(lo, -(-math.ceil(robot_px * robot_sizes) // 32) * 32)))
