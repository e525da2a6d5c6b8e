"""`camservo train detector`: dataset, training, ONNX export and metrics, in the deployment."""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from camservo.config import load_json, write_config
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import DatasetSummary, build_dataset, shuffled_split, split_groups
from camservo.detect.detector import Detector, OnnxDetector, TwoScaleDetector
from camservo.detect.hard_negatives import add_hard_negatives, whole_frame_recall
from camservo.detect.sources import LabelledImage, folder_images, spin_images, video_images
from camservo.detect.window import WindowedDetector
from camservo.errors import CamservoError
from camservo.events import EventSink, Progress, Result, ignore
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths as Deployment
from camservo.spin.schema import SpinLabels

WEIGHTS_FILE = "detector.pt"
ONNX_FILE = "detector.onnx"
WINDOW_ONNX_FILE = "detector_window.onnx"
HALF_ONNX_FILE = "detector_half.onnx"  # the whole frame at half the search's scale
METRICS_FILE = "metrics.json"
STEP = "train_detector"
HARD_NEGATIVES_RUN = "train_hard_negatives"  # the last steps' Ultralytics folder
GENTLE_RUN = "train_hard_negatives_gentle"  # those steps tried again at a lower rate


@dataclass(frozen=True)
class DetectorInput:
    """What the detector learns from: the deployment's labelled spins unless one is given.

    images: a folder or glob of pictures with YOLO labels, classes the label ids that are
    the robot (None: all); video with video_boxes: a video and the boxes drawn on a few of
    its frames (`camservo.detect.sources.VideoBoxes`).
    """

    images: str | None = None
    classes: tuple[int, ...] | None = None
    video: Path | None = None
    video_boxes: Path | None = None

    def describe(self) -> str:
        if self.images is not None:
            return f"images {self.images}"
        if self.video is not None:
            return f"video {self.video} with boxes {self.video_boxes}"
        return "spins"


SPINS = DetectorInput()


@dataclass(frozen=True)
class TrainSummary:
    weights: Path
    onnx: Path
    train_images: int
    val_images: int
    map50: float
    map50_95: float
    precision: float
    recall: float
    train_s: float
    total_s: float
    epochs: int
    crop_px: int
    window_px: int


def _images(
    deploy: Deployment, source: DetectorInput, cfg: DetectorTrainConfig, opened: ExitStack
) -> tuple[list[LabelledImage], tuple[list[int], list[int]], str]:
    """The pictures, their (train, validation) groups and how their boxes were made; the
    recordings they are read from stay open in opened."""
    if source.images is not None:
        images = folder_images(source.images, source.classes)
        groups = sorted({im.group for im in images})
        return images, shuffled_split(groups, cfg.val_share, cfg.seed), "drawn"
    if source.video is not None:
        if source.video_boxes is None:
            raise CamservoError(f"video {str(source.video)!r}: the boxes drawn on it are missing")
        images = video_images(source.video, source.video_boxes)
        groups = sorted({im.group for im in images})
        return images, split_groups(groups, min(cfg.val_spins, max(1, len(groups) - 1))), "linear"
    return _spins_images(deploy, cfg, opened)


# The groups (spins) of the k-th other robot model start at k times this: a model's spins
# keep their own groups, and its last val_spins validate.
MODEL_GROUPS = 10_000


def _spins_images(
    deploy: Deployment, cfg: DetectorTrainConfig, opened: ExitStack
) -> tuple[list[LabelledImage], tuple[list[int], list[int]], str]:
    """The labelled spins of this deployment's robot and of each other model's, a class
    each (cfg.class_names()); the last cfg.val_spins spins of each model validate."""
    models = {cfg.class_names()[0]: deploy, **model_deployments(deploy, cfg)}
    parts = [_one_model_spins(d, cfg, opened, cls) for cls, d in enumerate(models.values())]
    sizes = {m: part[3] for m, part in zip(models, parts, strict=True)}
    if len(set(sizes.values())) > 1:
        raise CamservoError(
            f"detector.other_models: the spins were filmed at {sizes}; one camera films "
            "every model (one picture size)"
        )
    images = [im for part in parts for im in part[0]]
    split = ([g for p in parts for g in p[1][0]], [g for p in parts for g in p[1][1]])
    return images, split, parts[0][2]


def model_deployments(deploy: Deployment, cfg: DetectorTrainConfig) -> dict[str, Deployment]:
    """The deployment of each other robot model (cfg.other_models, relative to deploy),
    where its spins and its heading network are."""
    found = {}
    for model, folder in cfg.other_models.items():
        other = Deployment(Path(deploy.root, folder))
        if not other.root.is_dir():
            raise CamservoError(
                f"detector.other_models: {model}'s deployment {folder!r} does not exist"
            )
        found[model] = other
    return found


def _one_model_spins(
    deploy: Deployment, cfg: DetectorTrainConfig, opened: ExitStack, cls: int
) -> tuple[list[LabelledImage], tuple[list[int], list[int]], str, tuple[int, int]]:
    """One deployment's labelled spins, of class cls, their groups apart from the others';
    their labelling method and picture size."""
    labels = load_json(
        deploy.require(deploy.spin_labels, "camservo label spins"), SpinLabels, "labels"
    )
    rec = opened.enter_context(Recording(deploy.require(deploy.spin_recording, "camservo spin")))
    n_spins = max(f.spin for f in labels.frames) + 1
    if cfg.val_spins >= n_spins:
        raise CamservoError(
            f"{deploy.root}: {cfg.val_spins} validation spins leave none of the {n_spins} "
            "to train on"
        )
    train, val = split_groups(list(range(n_spins)), cfg.val_spins)
    offset = cls * MODEL_GROUPS
    images = [
        replace(im, name=f"{im.name}m{cls}" if cls else im.name, group=im.group + offset, cls=cls)
        for im in spin_images(rec, labels)
    ]
    groups = ([g + offset for g in train], [g + offset for g in val])
    return images, groups, labels.method, tuple(labels.image_wh)


def half_scale_wh(search_wh: tuple[int, int]) -> tuple[int, int]:
    """The half-scale pass' input for a whole-frame search of search_wh."""
    return max(32, search_wh[0] // 2), max(32, search_wh[1] // 2)


def _search_wh(images: list[LabelledImage], cfg: DetectorTrainConfig) -> tuple[int, int]:
    """The whole-frame search's input: the pictures' size, shrunk to search_max_px."""
    h, w = images[-1].load().shape[:2]
    s = min(1.0, cfg.search_max_px / max(w, h))
    return max(32, round(w * s)), max(32, round(h * s))


def train_detector(
    deploy: Deployment,
    cfg: DetectorTrainConfig,
    events: EventSink = ignore,
    source: DetectorInput = SPINS,
) -> TrainSummary:
    """Dataset, training to a plateau, ONNX export and metrics; fails when it learned little."""
    from camservo.detect.yolo import export_onnx  # imports torch

    t0 = time.monotonic()
    spins = source == SPINS
    if cfg.other_models and not spins:  # said before any picture is read
        raise CamservoError(
            "detector.other_models: other robot models' spins train a detector on spins; "
            "pictures or a video teach one robot"
        )
    if spins:  # the steps before this one, named before anything is opened or written
        others = model_deployments(deploy, cfg).values()
        for model_deploy in [deploy, *others]:
            where = "" if model_deploy is deploy else f" -d {model_deploy.root}"
            model_deploy.require(model_deploy.spin_labels, f"camservo label spins{where}")
            model_deploy.require(model_deploy.spin_recording, f"camservo spin{where}")
    out = deploy.detector_dir
    out.mkdir(parents=True, exist_ok=True)
    with ExitStack() as opened:
        images, split, method = _images(deploy, source, cfg, opened)
        data = build_dataset(images, cfg, out / "dataset", split, cfg.class_names())
        search_wh = _search_wh(images, cfg)
        best, metrics, train_s, epochs, hard = _train(images, data, cfg, search_wh, events)
    weights = out / WEIGHTS_FILE
    shutil.copyfile(best, weights)
    thresholds = {"score_threshold": cfg.conf, "iou_threshold": cfg.iou}
    onnx = export_onnx(weights, search_wh, out / ONNX_FILE, **thresholds)
    export_onnx(weights, half_scale_wh(search_wh), out / HALF_ONNX_FILE, **thresholds)
    export_onnx(weights, (data.window_px,) * 2, out / WINDOW_ONNX_FILE, **thresholds)
    summary = TrainSummary(
        weights=weights,
        onnx=onnx,
        train_images=data.train_images,
        val_images=data.val_images,
        map50=metrics.get("metrics/mAP50(B)", 0.0),
        map50_95=metrics.get("metrics/mAP50-95(B)", 0.0),
        precision=metrics.get("metrics/precision(B)", 0.0),
        recall=metrics.get("metrics/recall(B)", 0.0),
        train_s=train_s,
        total_s=time.monotonic() - t0,
        epochs=epochs,
        crop_px=data.crop_px,
        window_px=data.window_px,
    )
    record = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(summary).items()}
    record |= {
        "source": source.describe(),
        "train_groups": data.train_groups,
        "val_groups": data.val_groups,
        "robot_px": data.robot_px,
        "largest_robot_px": data.largest_px,
        "search_wh": list(search_wh),
        "labels_method": method,
        "classes": list(cfg.class_names()),
        "hard_negatives": hard,
    }
    (out / METRICS_FILE).write_text(json.dumps(record, indent=1) + "\n")
    write_config(cfg, out / "detector_config.yaml")
    if summary.map50 < cfg.min_val_map50:
        raise CamservoError(
            f"the detector learned too little: validation mAP50 {summary.map50:.3f}, "
            f"{cfg.min_val_map50:g} wanted, after {epochs} epochs on {data.train_images} "
            "crops; check that the boxes sit on the robot, label more pictures, or train "
            "longer (--steps)"
        )
    events(
        Result(
            STEP,
            record,
            f"detector: val mAP50 {summary.map50:.3f}, recall {summary.recall:.3f} on "
            f"{summary.val_images} held-out crops; trained in {summary.train_s:.0f} s; "
            f"{summary.weights}, {summary.onnx}{_dropped(hard)}",
        )
    )
    return summary


def _dropped(hard: dict | None) -> str:
    """The closing line's note of a hard-negative round whose weights were dropped."""
    if not hard or hard.get("kept", True):
        return ""
    before, *after = hard["whole_frame_recall50"]
    found = " and ".join(f"{r:.0%}" for r in after)
    return (
        f"; the hard-negative round's weights were dropped: searching the held-out pictures "
        f"whole they found {found} of the robots, the first round's {before:.0%}"
    )


def _train(
    images: list[LabelledImage],
    data: DatasetSummary,
    cfg: DetectorTrainConfig,
    search_wh: tuple[int, int],
    events: EventSink,
) -> tuple[Path, dict[str, float], float, int, dict | None]:
    """Train on data's crops, the last hard_negative_steps with the hard negatives of
    images added: the weights kept, their metrics, the seconds and epochs taken, and
    what the hard negatives were (None: no such round)."""
    from camservo.detect.yolo import (  # imports torch
        epochs_run,
        schedule,
        train_yolo,
    )

    out = data.data_yaml.parent.parent
    for folder in ("train", HARD_NEGATIVES_RUN, GENTLE_RUN):
        if (out / folder).exists():
            shutil.rmtree(out / folder)
    first = cfg
    if cfg.hard_negative_round():
        first = cfg.model_copy(update={"steps": cfg.steps - cfg.hard_negative_steps})
    epochs, _ = schedule(first, data.train_images)
    events(Progress(STEP, "epochs", 0, epochs))

    def on_epoch(done: int) -> Callable[[int, int, dict[str, float]], None]:
        def report(epoch: int, of: int, metrics: dict[str, float]) -> None:
            map50 = metrics.get("metrics/mAP50(B)", 0.0)
            events(Progress(STEP, f"epochs (val mAP50 {map50:.3f})", done + epoch, done + of))

        return report

    args = (data.data_yaml, first, out, data.crop_px, data.train_images, on_epoch(0))
    best, metrics, train_s = train_yolo(*args)
    epochs = epochs_run(best)  # a plateau may have ended it early
    if not cfg.hard_negative_round():
        return best, metrics, train_s, epochs, None
    hard = add_hard_negatives(best, images, data, cfg, search_wh)
    if not hard["crops"]:  # nothing to train away
        return best, metrics, train_s, epochs, hard | {"epochs": 0}
    report = on_epoch(epochs)
    kept, kept_metrics, more_s, more_epochs, hard = _hard_negative_round(
        best, metrics, epochs, images, data, cfg, search_wh, hard, report
    )
    return kept, kept_metrics, train_s + more_s, epochs + more_epochs, hard


def _hard_negative_round(
    best: Path,
    metrics: dict[str, float],
    epochs: int,
    images: list[LabelledImage],
    data: DatasetSummary,
    cfg: DetectorTrainConfig,
    search_wh: tuple[int, int],
    hard: dict,
    report: Callable[[int, int, dict[str, float]], None],
) -> tuple[Path, dict[str, float], float, int, dict]:
    """The last steps from the first round's weights best, on the hard negatives added
    to data; the weights kept, their metrics, the seconds and epochs, and hard with what
    the round did. Its weights are kept where they still find the robots in the
    held-out pictures searched whole; else it is tried again at hard_negative_retry_lr,
    and else best and its metrics stand."""
    from camservo.detect.yolo import epochs_run, steps_per_epoch, train_yolo

    # A first round that ended early on a plateau needs no longer a second.
    steps_run = epochs * steps_per_epoch(cfg, data.train_images)
    last = cfg.model_copy(
        update={
            "model": str(best),
            "steps": min(cfg.hard_negative_steps, steps_run),
            "warmup_epochs": 0.0,
            "map50_patience_steps": 0,  # validation cannot see the boxes trained away
        }
    )
    train_images = data.train_images + int(hard["crops"])
    out = data.data_yaml.parent.parent

    # The last weights, not the best on validation: validation crops are around robots
    # and cannot see the false boxes this round trains away. At native resolution on ten
    # real pictures the best were those of its second epoch, precision 0.26 against the
    # last's 0.77 (docs/results/footage.md).
    def round_(name: str, lr: float | None) -> tuple[Path, dict[str, float], float, float]:
        args = (data.data_yaml, last, out, data.crop_px, train_images, report, name)
        kept, more, more_s = train_yolo(*args, keep="last", lr=lr)
        return kept, more, more_s, whole_frame_recall(kept, images, data, cfg, search_wh)

    first = whole_frame_recall(best, images, data, cfg, search_wh)
    floor = cfg.hard_negative_min_recall_share * first
    kept, more, more_s, after = round_(HARD_NEGATIVES_RUN, None)
    recall = [first, after]
    if after < floor and cfg.hard_negative_retry_lr:  # it unlearnt the robot: gentler
        kept, more, again_s, after = round_(GENTLE_RUN, cfg.hard_negative_retry_lr)
        more_s, recall = more_s + again_s, [*recall, after]
    hard |= {
        "epochs": epochs_run(kept),
        "train_s": round(more_s, 1),
        # the first round's, the round's, and the round's tried again at retry_lr
        "whole_frame_recall50": [round(r, 3) for r in recall],
        "kept": after >= floor,
    }
    if after < floor:
        return best, metrics, more_s, hard["epochs"], hard
    return kept, more, more_s, hard["epochs"], hard


def export_window_model(deploy: Deployment) -> Path:
    """The window model for a deployment trained before there was one."""
    from camservo.detect.yolo import export_onnx

    cfg = deploy.section("detector", DetectorTrainConfig)
    weights = deploy.require(deploy.detector_dir / WEIGHTS_FILE, "camservo train detector")
    window_px = cfg.window_px or _trained_window_px(deploy)
    return export_onnx(
        weights,
        (window_px,) * 2,
        deploy.detector_dir / WINDOW_ONNX_FILE,
        score_threshold=cfg.conf,
        iou_threshold=cfg.iou,
    )


def load_detector(
    path: Path, imgsz: int = 640, conf: float | None = None, iou: float | None = None
) -> Detector:
    """ONNX Runtime for .onnx files, Ultralytics (PyTorch) for .pt files.

    conf and iou None: the thresholds an ONNX file was exported with (its metadata), 0.25
    and 0.5 for weights.
    """
    path = Path(path)
    if path.suffix == ".onnx":
        return OnnxDetector(path, conf, iou)
    if path.suffix == ".pt":
        from camservo.detect.yolo import YoloDetector

        return YoloDetector(
            path, imgsz, 0.25 if conf is None else conf, 0.5 if iou is None else iou
        )
    raise CamservoError(f"detector model {str(path)!r} must be a .onnx or .pt file")


def load_whole_frame_detector(deploy: Deployment) -> Detector:
    """The trained ONNX detector on whole frames, at half scale too where it was exported."""
    cfg = deploy.section("detector", DetectorTrainConfig)
    whole = load_detector(
        deploy.require(deploy.detector_dir / ONNX_FILE, "camservo train detector"),
        conf=cfg.conf,
        iou=cfg.iou,
    )
    folder = deploy.detector_dir
    if not (folder / HALF_ONNX_FILE).is_file():
        return whole  # trained before there was a half-scale pass
    largest_px = _trained_metrics(deploy).get("largest_robot_px")
    if largest_px is None:
        return whole
    half = load_detector(folder / HALF_ONNX_FILE, conf=cfg.conf, iou=cfg.iou)
    return TwoScaleDetector(whole, half, float(largest_px), cfg.iou)


def load_deployment_detector(deploy: Deployment) -> Detector:
    """The trained ONNX detector, searching near the last box when the window model exists."""
    cfg = deploy.section("detector", DetectorTrainConfig)
    whole = load_whole_frame_detector(deploy)
    window_path = deploy.detector_dir / WINDOW_ONNX_FILE
    if not window_path.is_file():
        return whole
    window = load_detector(window_path, conf=cfg.conf, iou=cfg.iou)
    # The window model's input is the window: the size it was trained and exported for.
    window_px = window.meta.input_hw[0] if isinstance(window, OnnxDetector) else 224
    return WindowedDetector(whole, window, window_px, cfg.window_sure_score)


def _trained_window_px(deploy: Deployment) -> int:
    """The window the detector was trained for (metrics.json), 224 px for older ones."""
    return int(_trained_metrics(deploy).get("window_px", 224))


def _trained_metrics(deploy: Deployment) -> dict:
    """The detector step's metrics.json ({} where there is none)."""
    path = deploy.detector_dir / METRICS_FILE
    if not path.is_file():
        return {}
    try:
        metrics = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise CamservoError(f"detector metrics {str(path)!r} cannot be read: {err}") from None
    if not isinstance(metrics, dict):
        raise CamservoError(f"detector metrics {str(path)!r} is not a JSON object")
    return metrics
