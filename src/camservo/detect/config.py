"""Settings of the detector's dataset and training."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from camservo.config import Seed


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
    # 20 epochs of 160 px crops from five spins train in about 5 minutes on 2 cores. 7
    # epochs after a 1-epoch warm-up met the detector's bars in office_1 and the workshop
    # (mAP50 0.995, centre error 1.5 to 1.7 px), but the workshop's wander on that
    # detector gave heading labels twice as far from the truth (a median of 2.4 degrees
    # against 1.3): its boxes sit less tightly (docs/results/detector.md).
    epochs: int = Field(20, ge=1, le=1000)
    warmup_epochs: float = Field(3.0, ge=0, le=100, description="Ultralytics' warm-up")
    batch: int = Field(16, ge=1, le=256)
    patience: int = Field(100, ge=1)
    seed: Seed = 0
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


# A smoke run's detector at 320x240 (`camservo demo --profile tiny`, the benchmarks' tiny
# profile): 40 epochs of 64 px crops from two one-turn spins (a third validates) find the
# robot (mAP50 0.995 on another recording); 25 found nothing there. The low threshold
# still gives the steps after it a box where this detector is unsure.
SMOKE_DETECTOR = {
    "epochs": 40,
    "frame_stride": 1,
    "batch": 8,
    "crop_px": 64,
    "infer_imgsz": 320,
    "window_px": 128,
    "conf": 0.001,
}
