"""What was tried on the real pictures beyond the default detector, scored on DATA/test.

A detector trained by `real_images` (its deployment's detector folder) is scored at a
scan of thresholds with its whole-frame search (both passes) and with five changes
around it:

- flip: the search on the picture and on its mirror image, boxes found by both kept at
  their mean score, the others at half theirs;
- lens mask: boxes mostly on pixels that are dark (under 24 levels) in every training
  picture are dropped;
- ground prior: boxes whose height is off the straight line fitted to the training
  robots' heights against their bottom rows (by more than 1.25 times the training
  robots' own spread) are dropped;
- fine pass: a third pass with the picture's long side at `--fine-px` (1024), whose
  boxes count only where smaller than `--fine-under-px` (40) both ways: far robots;
- hard negatives (`--mine OUT`): boxes scored at least 0.05 on the training pictures that
  overlap no robot give crops (4 each, at each scale the dataset has) added to the
  dataset, and training goes on for `--mine-epochs` more epochs from the trained weights;
  `--mine-crops 0` trains on without them, the control; `--mine-keep best` ends on the
  weights best on validation instead of the last. The detector step does the same
  within its steps (camservo.detect.hard_negatives); the others are not in camservo.

    .venv/bin/python -m benchmarks.footage_parts.real_images_tried DETECTOR_DIR [--mine OUT]

`--time-1080p` adds real_images' whole-frame timing of the same weights at 1920x1080.
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from benchmarks.footage_parts.real_images import DATA, ROBOT_CLASS, matches, whole_frame_ms_1080p
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import crop_labels, robot_crop_origin
from camservo.detect.detector import Detection, OnnxDetector, TwoScaleDetector, merged
from camservo.detect.sources import folder_images
from camservo.detect.steps import half_scale_wh
from camservo.detect.yolo import export_onnx, train_yolo
from camservo.types import Box, Frame

THRESHOLDS = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)
LOW_SCORE = 0.05
Search = Callable[[np.ndarray], list[Detection]]


def search(detector_dir: Path, search_max_px: int, wh: tuple[int, int]) -> Search:
    """The two-pass whole-frame search of detector_dir's weights at LOW_SCORE."""
    s = min(1.0, search_max_px / max(wh))
    full_wh = (round(wh[0] * s), round(wh[1] * s))
    passes = []
    for pass_wh in (full_wh, half_scale_wh(full_wh)):
        path = detector_dir / f"tried_{pass_wh[0]}x{pass_wh[1]}.onnx"
        if not path.is_file():
            export_onnx(detector_dir / "detector.pt", pass_wh, path, score_threshold=LOW_SCORE)
        passes.append(OnnxDetector(path, LOW_SCORE, 0.5))
    largest = json.loads((detector_dir / "metrics.json").read_text())["largest_robot_px"]
    two = TwoScaleDetector(*passes, largest, 0.5)
    return lambda image: two.detect(Frame(image_bgr=image, t_s=0.0, index=0))


def fine_pass(find: Search, detector_dir: Path, wh: tuple[int, int], px: int, under_px: float):
    """find, and a third pass with the long side at px keeping only its boxes under
    under_px wide and high (in the picture's pixels): far robots at a larger scale."""
    s = px / max(wh)
    fine_wh = (round(wh[0] * s), round(wh[1] * s))
    path = detector_dir / f"tried_{fine_wh[0]}x{fine_wh[1]}.onnx"
    if not path.is_file():
        export_onnx(detector_dir / "detector.pt", fine_wh, path, score_threshold=LOW_SCORE)
    fine = OnnxDetector(path, LOW_SCORE, 0.5)

    def both(image: np.ndarray) -> list[Detection]:
        found = fine.detect(Frame(image_bgr=image, t_s=0.0, index=0))
        small = [d for d in found if max(d.box.width_px, d.box.height_px) < under_px]
        return merged(find(image) + small, 0.5)

    return both


def flipped(find: Search) -> Search:
    def both(image: np.ndarray) -> list[Detection]:
        w = image.shape[1]
        a = find(image)
        b = [
            Detection(Box(w - d.box.u2, d.box.v1, w - d.box.u1, d.box.v2), d.score, d.cls)
            for d in find(np.ascontiguousarray(image[:, ::-1]))
        ]
        both_ways = []
        for d in a:
            m = max(b, key=lambda e: e.box.iou(d.box), default=None)
            agree = m is not None and m.box.iou(d.box) >= 0.5
            both_ways.append(Detection(d.box, (d.score + m.score) / 2 if agree else d.score / 2))
        both_ways += [
            Detection(e.box, e.score / 2) for e in b if all(e.box.iou(d.box) < 0.5 for d in a)
        ]
        return merged(both_ways, 0.5)

    return both


def lens_mask(find: Search, train_images: list[np.ndarray]) -> Search:
    dead = np.max(np.stack([cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in train_images]), 0) < 24
    integral = cv2.integral(dead.astype(np.float32))

    def share(b: Box) -> float:
        u1, v1, u2, v2 = (round(x) for x in b.xyxy_px)
        area = integral[v2, u2] - integral[v1, u2] - integral[v2, u1] + integral[v1, u1]
        return area / max(1, (u2 - u1) * (v2 - v1))

    return lambda image: [d for d in find(image) if share(d.box) < 0.5]


def ground_prior(find: Search, train_boxes: list[Box], tol: float = 1.25) -> Search:
    pts = np.array([(b.v2, b.height_px) for b in train_boxes])
    a, c = np.polyfit(pts[:, 0], pts[:, 1], 1)
    ratios = pts[:, 1] / (a * pts[:, 0] + c)

    def fits(b: Box) -> bool:
        predicted = a * b.v2 + c
        return predicted > 0 and ratios.min() / tol <= b.height_px / predicted <= ratios.max() * tol

    return lambda image: [d for d in find(image) if fits(d.box)]


def scan(find: Search, test: list) -> dict[str, list[float]]:
    """recall50 and precision50 at each of THRESHOLDS."""
    found_at = [find(im.load()) for im in test]
    out = {}
    for th in THRESHOLDS:
        robots = found = n_dets = 0
        for im, dets in zip(test, found_at, strict=True):
            dets = [d for d in dets if d.score >= th]
            n_dets, robots = n_dets + len(dets), robots + len(im.boxes)
            found += len(matches(dets, im.boxes))
        out[str(th)] = [round(found / robots, 3), round(found / max(1, n_dets), 3)]
    return out


def mine(
    detector_dir: Path, out: Path, search_max_px: int, epochs: int, crops: int, keep: str
) -> Path:
    """Train on from detector_dir's weights with crops around its false boxes added; keep
    the round's "last" or "best" weights."""
    metrics = json.loads((detector_dir / "metrics.json").read_text())
    train = [
        im
        for im in folder_images(str(DATA / "train"), [ROBOT_CLASS])
        if im.group in set(metrics["train_groups"])
    ]
    find = search(detector_dir, search_max_px, train[0].load().shape[1::-1])
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(detector_dir / "dataset", out / "dataset")
    data_yaml = out / "dataset" / "data.yaml"
    data_yaml.write_text(
        data_yaml.read_text().replace(
            str((detector_dir / "dataset").resolve()), str((out / "dataset").resolve())
        )
    )
    rng, mined, added = np.random.default_rng(0), 0, 0
    crop_px = metrics["crop_px"]
    for im in train:
        image = im.load()
        false = [d.box for d in find(image) if max(d.box.iou(b) for b in im.boxes) < 0.3]
        mined += len(false)
        s = search_max_px / max(image.shape[:2])
        views = [(1.0, image)] + (
            [(s, cv2.resize(image, None, fx=s, fy=s, interpolation=cv2.INTER_AREA))]
            if s < 1
            else []
        )
        for k, (scale, view) in enumerate(views):
            h, w = view.shape[:2]
            cwh = (min(crop_px, w), min(crop_px, h))
            robots = tuple(Box(*(x * scale for x in b.xyxy_px)) for b in im.boxes)
            for j, box in enumerate(false):
                for r in range(crops):
                    u, v = robot_crop_origin(
                        Box(*(x * scale for x in box.xyxy_px)), (w, h), cwh, rng
                    )
                    stem = out / "dataset" / "{}" / "train" / f"{im.name}_{k}_hn{j}_{r}"
                    cv2.imwrite(
                        str(stem).format("images") + ".jpg", view[v : v + cwh[1], u : u + cwh[0]]
                    )
                    label = crop_labels(robots, (u, v), cwh)
                    Path(str(stem).format("labels") + ".txt").write_text(label + "\n" * bool(label))
                    added += 1
    n_train = len(list((out / "dataset" / "images" / "train").glob("*.jpg")))
    cfg = DetectorTrainConfig(
        model=str((detector_dir / "detector.pt").resolve()), epochs=epochs, warmup_epochs=0.0
    )
    kept, round2, train_s = train_yolo(data_yaml, cfg, out, crop_px, n_train, keep=keep)
    shutil.copyfile(kept, out / "detector.pt")
    summary = {
        "false_boxes": mined,
        "crops_added": added,
        "epochs": epochs,
        "train_s": round(train_s, 1),
        "val_map50": round(round2.get("metrics/mAP50(B)", 0.0), 4),
    }
    (out / "metrics.json").write_text(json.dumps({**metrics, "hard_negatives": summary}, indent=1))
    return out


def measure(
    detector_dir: Path, search_max_px: int, fine: tuple[int, float] = (1024, 40.0)
) -> dict[str, object]:
    train = folder_images(str(DATA / "train"), [ROBOT_CLASS])
    test = folder_images(str(DATA / "test"), [ROBOT_CLASS])
    wh = test[0].load().shape[1::-1]
    find = search(detector_dir, search_max_px, wh)
    variants = {
        "search": find,
        "flip": flipped(find),
        "lens_mask": lens_mask(find, [im.load() for im in train]),
        "ground_prior": ground_prior(find, [b for im in train for b in im.boxes]),
        "fine_pass": fine_pass(find, detector_dir, wh, *fine),
    }
    scans = {name: scan(f, test) for name, f in variants.items()}
    return {
        "detector": str(detector_dir),
        "search_max_px": search_max_px,
        "fine_pass": {"px": fine[0], "under_px": fine[1]},
        "thresholds": "recall50, precision50 at each score threshold",
        **scans,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("detector_dir", type=Path)
    parser.add_argument("--search-max-px", type=int, default=640)
    parser.add_argument("--mine", type=Path, default=None)
    parser.add_argument("--mine-epochs", type=int, default=6)
    parser.add_argument("--mine-crops", type=int, default=4)
    parser.add_argument("--mine-keep", choices=("last", "best"), default="last")
    parser.add_argument("--time-1080p", action="store_true", help="and real_images' timing")
    parser.add_argument("--fine-px", type=int, default=1024)
    parser.add_argument("--fine-under-px", type=float, default=40.0)
    args = parser.parse_args()
    folder = args.detector_dir
    if args.mine is not None:
        mined = (args.mine_epochs, args.mine_crops, args.mine_keep)
        folder = mine(folder, args.mine, args.search_max_px, *mined)
    out = measure(folder, args.search_max_px, (args.fine_px, args.fine_under_px))
    if args.time_1080p:
        cfg = DetectorTrainConfig(search_max_px=args.search_max_px)
        picture = sorted((DATA / "test").glob("*.jpg"))[0]
        out["whole_frame_ms_1080p"] = whole_frame_ms_1080p(folder, cfg, picture, folder)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
