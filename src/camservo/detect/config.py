"""Settings of the detector's dataset and training."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class DetectorTrainConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    model: str = Field(
        "yolov8n.yaml",
        description="an Ultralytics model yaml (trains from scratch) or a .pt weights file",
    )
    crop_px: int = Field(
        160,
        ge=64,
        le=1280,
        description="training crops, at full camera resolution, so the model sees the robot "
        "at the scale it will detect it",
    )
    crops_per_frame: int = Field(1, ge=1, le=8)
    background_crops: float = Field(
        0.15, ge=0, le=1, description="share of extra crops without the robot"
    )
    frame_stride: int = Field(2, ge=1, le=100, description="use every n-th spin frame")
    val_spins: int = Field(1, ge=1, description="spins held out for validation")
    # From random weights, office_1's spins: validation mAP50 stays near 0 for 4 to 5
    # epochs, then reaches 0.98 to 0.99 within two. 7 epochs with a 1-epoch warm-up gave
    # mAP50 0.995 and a 1.7 px centre error on another recording; 20 epochs (5 minutes)
    # gave 0.995 and 0.8 px (benchmarks/detector.py, docs/results/detector.md).
    epochs: int = Field(7, ge=1, le=1000)
    warmup_epochs: float = Field(1.0, ge=0, le=100, description="Ultralytics' warm-up")
    batch: int = Field(16, ge=1, le=256)
    patience: int = Field(100, ge=1)
    seed: int = 0
    infer_imgsz: int = Field(640, ge=64, le=2048, description="inference on the whole frame")
    window_px: int = Field(
        224, ge=64, le=1024, description="while tracking, search this square around the last box"
    )
    # In the 45-minute wanders false boxes scored under 0.6 in 99 % of frames and the robot
    # over 0.6 in 94.5 to 100 % (the workshop the least; benchmarks/detector_scores.py).
    window_sure_score: float = Field(
        0.6, ge=0, lt=1, description="a window whose best box scores less: search the frame"
    )
    conf: float = Field(0.25, gt=0, lt=1)
    iou: float = Field(0.5, gt=0, lt=1)
