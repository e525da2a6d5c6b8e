"""Table I's rows and profiles: which models, rooms, minutes and epochs each profile runs.

Plain data, apart from benchmarks/orientation.py's torch and simulator: the harness reads
it to know what the orientation benchmark leaves for the benchmarks after it.
"""

from __future__ import annotations

from pathlib import Path

from benchmarks.common import ORIENT_ROOMS, TINY_CAMERA, TINY_DETECTOR
from benchmarks.orientation_rows import CHECKED_MODEL, DEFAULT_MODEL, FROZEN_MODEL

__all__ = ["CAMERA", "MODELS", "PROFILES", "outputs", "run_name"]

# Every row but the last trains the whole network on freshly augmented crops every epoch
# (orient.frozen_blocks null, the default), as the paper does.
WHOLE = {"frozen_blocks": None}
MODELS = {
    "Pure Regression": {"head": "regression", "pooling": "avg", "fc_layers": 1, **WHOLE},
    "Avg Pool - 1 FC": {"head": "bins", "pooling": "avg", "fc_layers": 1, **WHOLE},
    "Max Pool - 1 FC": {"head": "bins", "pooling": "max", "fc_layers": 1, **WHOLE},
    "Avg Pool - 5 FC": {"head": "bins", "pooling": "avg", "fc_layers": 5, **WHOLE},
    "Max Pool - 5 FC": {"head": "bins", "pooling": "max", "fc_layers": 5, **WHOLE},
    "(sin, cos)": {"head": "sincos", "pooling": "avg", "fc_layers": 1, **WHOLE},
    # Not in the paper: its augmentations plus left-right mirrored crops and headings (the
    # shipped default). The rows above are the paper's: no mirroring.
    DEFAULT_MODEL: {"head": "bins", "pooling": "avg", "fc_layers": 1, "mirror": True, **WHOLE},
    # The (sin, cos) baseline with the default's mirrored crops: on scarce data the plain
    # (sin, cos) matched the default in three rooms and flipped 12.5 % in empty_room.
    "(sin, cos), mirrored": {
        "head": "sincos",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        **WHOLE,
    },
    # Labels only where the box kept its size within 20 % (orient_labels.max_size_ratio).
    CHECKED_MODEL: {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "labels": {"max_size_ratio": 1.2},
        **WHOLE,
    },
    # Labels over 1.5 s instead of 1 s: closer to the truth in all five rooms
    # (benchmarks/orient_labels.py), for a tenth fewer labelled frames in four of them.
    "Avg Pool - 1 FC, mirrored, 1.5 s labels": {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "labels": {"interval_s": 1.5},
        **WHOLE,
    },
    # Crops shifted and scaled as a detector's box errs, and partly hidden under noise as
    # a passer-by hides the robot: the workshop's misses (benchmarks/orient_confidence.py).
    "Avg Pool - 1 FC, mirrored, box jitter and erasing": {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "box_jitter": 0.15,
        "erase_p": 0.5,
        **WHOLE,
    },
    # The fast option: the default with Lite0's first 15 blocks frozen, trained on the
    # cached features of a few augmented copies of each crop for up to 20 epochs with
    # early stop (the profile's epochs and min_steps are for the rows above).
    FROZEN_MODEL: {
        "head": "bins",
        "pooling": "avg",
        "fc_layers": 1,
        "mirror": True,
        "frozen_blocks": 15,
        "epochs": 20,
        "patience": 4,
    },
}
# The full 40 minutes give ~220 batches of 32 an epoch, the scarce 5 minutes ~28: with
# min_steps the scarce runs get more epochs, for a comparable number of steps.
PROFILES = {
    "quick": {
        "rooms": ORIENT_ROOMS["quick"],
        "minutes": 8.0,
        "test_minutes": 2.0,
        "scarce_minutes": 3.0,
        "epochs": {"full": 3, "scarce": 3},
        "min_steps": 150,
        "models": ["Pure Regression", "Avg Pool - 1 FC", "(sin, cos)"],
        "analysed_model": "Avg Pool - 1 FC",  # the other benchmarks' default
        "workers": 1,
        "timing": "one thread each, rooms two at a time",
    },
    "full": {
        "rooms": ORIENT_ROOMS["full"],
        "minutes": 45.0,
        "test_minutes": 5.0,
        "scarce_minutes": 5.0,
        "epochs": {"full": 6, "scarce": 6},
        "min_steps": 800,
        "models": list(MODELS),
        "analysed_model": DEFAULT_MODEL,
        "workers": 1,
        "timing": "one thread each, with one to three other jobs: not a clean timing",
    },
    # A smoke run of every code path at 320x240 on detector.py's tiny detector: a
    # half-minute wander, one epoch of 48 px crops, the rows the other benchmarks read
    # (trials, latency, gui_viewer: Avg Pool - 1 FC; the analyses: the default;
    # orient_label_check: the size-checked labels too). Its errors mean nothing.
    "tiny": {
        "rooms": ORIENT_ROOMS["tiny"],
        "minutes": 0.5,
        "test_minutes": 0.1,
        "scarce_minutes": 0.2,
        "epochs": {"full": 1, "scarce": 1},
        "min_steps": 0,
        "models": ["Avg Pool - 1 FC", DEFAULT_MODEL, CHECKED_MODEL, FROZEN_MODEL],
        "analysed_model": DEFAULT_MODEL,
        "workers": 0,  # a worker process costs more than these few crops
        "timing": "a smoke run",
        "camera": TINY_CAMERA,
        "deployment": {
            "detector": TINY_DETECTOR,
            "orient_labels": {"min_move_px": 4.0},
        },
        "train": {"batch": 16, "net": {"crop_px": 48}},
        "frozen_train": {"epochs": 1, "min_steps": 0, "feature_copies": 2},
    },
}
CAMERA = {"width_px": 640, "height_px": 480}  # unless the profile has a camera of its own


def outputs(work: Path, profile: str) -> list[Path]:
    """What the benchmarks after this one read: per room the wander and every row trained."""
    prof = PROFILES[profile]
    out = []
    for room in prof["rooms"]:
        root = work / profile / room
        out += [root / "wander" / "recording", root / "wander" / "orientation_labels.npz"]
        out += [
            root / "orient" / run_name(data, model) / "orientation.onnx"
            for data in ("full", "scarce")
            for model in prof["models"]
        ]
    return out


def run_name(data: str, model: str) -> str:
    return "".join(c for c in f"{data}_{model}" if c.isalnum() or c == "_")
