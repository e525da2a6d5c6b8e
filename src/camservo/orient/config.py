"""Settings of the orientation network and its training."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from camservo.config import Seed


class OrientNetConfig(BaseModel):
    """The network, as DESIGN.md section 3 and the paper's Table I name its variants."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    backbone: Literal["efficientnet_lite0", "efficientnet_b0"] = "efficientnet_lite0"
    pretrained: bool = Field(True, description="ImageNet weights (Lite0's come from a wheel)")
    pooling: Literal["avg", "max"] = "avg"
    fc_layers: Literal[1, 5] = 1
    head: Literal["bins", "regression", "sincos"] = Field(
        "bins", description="bins: the paper's; regression: its baseline; sincos: ours"
    )
    n_bins: int = Field(100, ge=4, le=720)
    hidden: int = Field(256, ge=8, description="width of the hidden layers of the 5-FC head")
    # 96 px: the turtlebot2's box at 640x480 is about 74 px (median longest side), 96 px
    # with the margin, so this is the camera's own resolution; a 128 px input only
    # upsamples and costs 1.5 times as much a step (benchmarks/orient_step_cost.py).
    # The paper's 8x8 features need 256 px.
    crop_px: int = Field(96, ge=32, le=512, description="square input; 256 gives 8x8 features")
    margin: float = Field(0.15, ge=0, le=1, description="box enlarged by this share per side")
    # On the test minutes of ten demo deployments, reading the mirrored crop too lowered
    # the median error against the truth in eight (by 0.2 to 1.8 degrees) and raised it in
    # two (by 0.2, and by 3.4 on the weakest network); flips against the truth were none in
    # eight of ten, against four of ten from one crop (docs/results/orientation.md).
    mirror_average: bool = Field(
        True,
        description="read each crop and its left-right mirror image and average the two "
        "headings (the mirror's mirrored back); off wherever orient.mirror is off (a robot "
        "that does not look the same in a mirror)",
    )


# Lite0 has 16 blocks. Freezing the first 15 trains the last block, the head convolution
# and the head: on office_1's full data 1.65 degrees against the labels (the whole network:
# 1.65 in Table I) in a fraction of the time, but 4.24 on its scarce data against 3.49;
# 13 frozen blocks were no better. So the whole network stays the default and frozen
# blocks an option (orient.frozen_blocks: 15, epochs: 20; docs/results/orient_train_time.md),
# and the background trainer of the wander uses them (orient_live.frozen_blocks).
FROZEN_BLOCKS = 15


class OrientTrainConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    net: OrientNetConfig = OrientNetConfig()
    alpha: float = Field(1.0, ge=0, description="weight of the bin cross-entropy L_D")
    # Six epochs of the full 40 minutes at 5 frames a second are ~1300 steps; validation
    # stopped improving before that in office_1 and workshop. With frozen blocks an epoch
    # costs seconds: office_1's validation improved up to epoch 15 of 20 (set epochs: 20).
    epochs: int = Field(6, ge=1, le=1000)
    min_steps: int = Field(
        800, ge=0, description="at least this many batches: small (scarce) data gets more epochs"
    )
    batch: int = Field(32, ge=1, le=1024)
    lr: float = Field(1e-3, gt=0)
    weight_decay: float = Field(1e-4, ge=0)
    workers: int = Field(2, ge=0, le=16)
    seed: Seed = 0
    test_minutes: float = Field(5.0, ge=0, description="the recording's last minutes: test")
    val_share: float = Field(0.1, ge=0, lt=1, description="the rest's last share: validation")
    scarce_minutes: float | None = Field(
        None, gt=0, description="train on the first minutes only (the paper's scarce runs: 5)"
    )
    # Mirrored crops halved the scarce-data error in office_1 and workshop and left the
    # full-data error about where it was (benchmarks/orientation.py, "mirrored" rows).
    # A robot that does not look the same in a mirror must turn this off.
    mirror: bool = Field(
        True,
        description="augment with left-right mirrored crops and headings (a symmetric robot)",
    )
    # Two augmentations the paper lacks, off: on the workshop's full data they raised the
    # median and left the flips from its passer-by frames (README, Table I).
    box_jitter: float = Field(
        0.0, ge=0, lt=0.5, description="crops shifted by up to this share, scaled by 1 +- it"
    )
    erase_p: float = Field(
        0.0, ge=0, le=1, description="chance that a rectangle of a crop is hidden under noise"
    )
    # Straight driving favours the room's long axis, so the depth direction of a far
    # camera has few labels; weighting evens what each epoch sees.
    balance_sectors: bool = Field(
        True, description="draw training labels so that each 30-degree sector weighs the same"
    )
    frozen_blocks: int | None = Field(
        None,
        ge=0,
        le=16,
        description="Lite0's first blocks kept frozen and run once per crop copy "
        "(cached); none: the whole network trains on every crop",
    )
    finetune_epochs: int = Field(
        0,
        ge=0,
        le=100,
        description="with frozen blocks: then this many epochs of the whole network at a "
        "tenth of the rate, on freshly augmented crops",
    )
    feature_copies: int = Field(
        4,
        ge=1,
        le=32,
        description="copies of each training crop cached: one plain, the rest augmented",
    )
    # Off by default: the one-cycle rate rises over the first epochs, and a stop then
    # keeps a model from before the rate fell (the demo's 6-minute wander: 84 degrees
    # after 8 epochs). The frozen-block recipe uses 4.
    patience: int = Field(
        0,
        ge=0,
        description="stop after this many epochs without a better validation error (0: never)",
    )

    @model_validator(mode="before")
    @classmethod
    def _mirror_average_follows_mirror(cls, data: object) -> object:
        """A robot that does not look the same in a mirror reads no mirrored crop either,
        whatever net.mirror_average says (a config written back spells out its default)."""
        if not isinstance(data, dict) or data.get("mirror", True):
            return data
        net = data.get("net", {})
        net = net.model_dump() if isinstance(net, OrientNetConfig) else dict(net)
        return {**data, "net": {**net, "mirror_average": False}}

    @model_validator(mode="after")
    def _frozen_needs_pretrained_lite0(self) -> OrientTrainConfig:
        if self.frozen_blocks is not None and (
            self.net.backbone != "efficientnet_lite0" or not self.net.pretrained
        ):
            raise ValueError(
                "frozen_blocks needs the pretrained efficientnet_lite0 backbone "
                f"(got {self.net.backbone}, pretrained={self.net.pretrained}); set it to null"
            )
        return self


class OrientLabelConfig(BaseModel):
    """How box-to-box heading labels are made from a wander recording."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    # 1 s: the best of 0.3, 0.5 and 1 s against the true heading (benchmarks/orient_labels.py);
    # 1.5 s labels are better still, but the workshop's network trained on them erred more
    # against the truth (benchmarks/orient_label_check.py).
    interval_s: float = Field(1.0, gt=0, le=10, description="time between the two boxes")
    # 0.15 box sizes is the 8 px that labelled the turtlebot2 in Table I (its box is about
    # 55 px at 640x480); the minibot's 13 px box in the workshop needs 2 px.
    min_move_box: float = Field(
        0.15, ge=0, le=10, description="less motion than this many box sizes: no label"
    )
    min_move_px: float = Field(2.0, ge=0, description="less motion than this: no label")
    max_interval_s: float | None = Field(
        None,
        gt=0,
        le=30,
        description="a box that moved too little waits this long at most (null: 3 intervals)",
    )
    turn_pad_s: float = Field(
        0.4, ge=0, le=5, description="after a turn command ends the robot still spins down"
    )
    # Off: at 1.2 it cleans the workshop's labels (benchmarks/orient_labels.py), but the
    # network trained on them is no better on the test minutes (orient_label_check.py).
    max_size_ratio: float | None = Field(
        None, gt=1, le=10, description="a box that changes size more than this: no label"
    )

    @model_validator(mode="after")
    def _interval_within_max(self) -> OrientLabelConfig:
        if self.max_interval_s is not None and self.max_interval_s < self.interval_s:
            raise ValueError(
                f"max_interval_s ({self.max_interval_s:g}) must be at least interval_s "
                f"({self.interval_s:g})"
            )
        return self

    @property
    def longest_interval_s(self) -> float:
        return 3.0 * self.interval_s if self.max_interval_s is None else self.max_interval_s


def epochs_for(cfg: OrientTrainConfig, batches_per_epoch: int) -> int:
    """cfg.epochs, or more where that many epochs of a small set fall short of min_steps."""
    return max(cfg.epochs, -(-cfg.min_steps // max(1, batches_per_epoch)))


class LiveTrainConfig(BaseModel):
    """Training the heading network in the background while the robot wanders."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    # Its own split, whatever orient.frozen_blocks is: the cheapest network that tells when
    # more wandering stops helping, so that the trainer keeps up with the wander.
    frozen_blocks: int = Field(
        FROZEN_BLOCKS, ge=0, le=16, description="Lite0's blocks it keeps frozen"
    )
    round_s: float = Field(30.0, gt=0, le=600, description="wander seconds between rounds")
    epochs_per_round: int = Field(3, ge=1, le=100)
    # Validation frames come in whole chunks of the wander, not single frames: a frame's
    # neighbours look almost the same, so they would flatter the error.
    val_chunk_s: float = Field(10.0, gt=0, le=600, description="the wander cut into chunks")
    val_every: int = Field(5, ge=2, le=100, description="every n-th chunk is validation")
    min_minutes: float = Field(3.0, ge=0, le=600, description="never end the wander earlier")
    patience_rounds: int = Field(
        3, ge=1, le=100, description="rounds without a better validation median: it has stopped"
    )
    min_gain_deg: float = Field(
        0.1, ge=0, le=180, description="a smaller fall of the median is no improvement"
    )
    frames_per_s: float = Field(
        5.0, gt=0, le=120, description="frames handed to the trainer (the wanders' rate)"
    )
    queue_frames: int = Field(
        600, ge=10, le=100000, description="frames waiting for the trainer; more are dropped"
    )
