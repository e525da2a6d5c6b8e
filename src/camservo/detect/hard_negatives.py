"""Hard negatives: where a detector in training sees robots that are not there.

A detector that learned from crops around the robots has seen little of the rest of its
pictures. After the first part of its training it searches its own training pictures
whole, as the deployment will. A box it puts away from every robot (IoU under
NOT_A_ROBOT_IOU with each) is a hard negative. Crops around the highest scored of them
join the training set for the rest of the steps, labelled with whatever robots they
hold.

Such a round can also do harm: in the workshop demo, one on crops around the room's
walker left weights that found no robot in a whole picture at all, while validation on
crops around the robot still scored 0.995 (docs/results/detector.md). So the detector
step keeps the round's weights only where they still find the robots of the held-out
pictures searched whole (`whole_frame_recall`), and tries it again more gently where
they do not.
"""

from __future__ import annotations

import math
from pathlib import Path

from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import DatasetSummary, add_crops_around, view_scales
from camservo.detect.detector import Detector
from camservo.detect.sources import LabelledImage
from camservo.types import Box, Frame

NOT_A_ROBOT_IOU = 0.3
MAX_PICTURES = 100  # spread over the training pictures: a spin's neighbouring frames are alike
CROPS_PER_BOX = 4
# Of the training crops: the robots stay what most crops show.
MAX_SHARE = 0.5


def false_boxes(
    detector: Detector, pictures: list[LabelledImage], cfg: DetectorTrainConfig
) -> list[tuple[float, int, LabelledImage, Box]]:
    """(score, views, picture, box) of each box away from every robot of the pictures;
    views is how many views (cfg's scales) of the picture the dataset crops."""
    found = []
    for n, im in enumerate(pictures):
        image = im.load()
        n_views = len(view_scales(image.shape, cfg))
        for d in detector.detect(Frame(image_bgr=image, t_s=float(n), index=n)):
            if all(d.box.iou(robot) < NOT_A_ROBOT_IOU for robot in im.boxes):
                found.append((d.score, n_views, im, d.box))
    return found


def add_hard_negatives(
    weights: Path,
    images: list[LabelledImage],
    data: DatasetSummary,
    cfg: DetectorTrainConfig,
    search_wh: tuple[int, int],
) -> dict[str, float | int]:
    """Mine the training pictures with weights and add crops around what it found to
    data's training crops; what was found and added. Found boxes all under cfg.conf,
    which the deployment would not take for robots, add nothing."""
    from camservo.detect.yolo import YoloDetector  # imports torch

    train = set(data.train_groups)
    pictures = [im for im in images if im.group in train]
    pictures = pictures[:: max(1, math.ceil(len(pictures) / MAX_PICTURES))]
    detector = YoloDetector(weights, max(search_wh), cfg.hard_negative_score, cfg.iou)
    found = sorted(false_boxes(detector, pictures, cfg), key=lambda f: -f[0])
    best_score = found[0][0] if found else 0.0
    # None that the deployment would take for a robot: nothing to train away.
    usable = found if best_score >= cfg.conf else []
    budget = MAX_SHARE * data.train_images
    chosen: dict[int, tuple[LabelledImage, list[Box]]] = {}
    for _, n_views, im, box in usable:
        budget -= CROPS_PER_BOX * n_views
        if budget < 0:
            break
        chosen.setdefault(id(im), (im, []))[1].append(box)
    added = add_crops_around(
        data, [(im, tuple(boxes)) for im, boxes in chosen.values()], cfg, CROPS_PER_BOX
    )
    return {
        "pictures": len(pictures),
        "false_boxes": len(found),
        "best_score": round(best_score, 3),
        "boxes_used": sum(len(boxes) for _, boxes in chosen.values()),
        "crops": added,
    }


MAX_CHECKED = 40  # held-out pictures searched whole per weights


def whole_frame_recall(
    weights: Path,
    images: list[LabelledImage],
    data: DatasetSummary,
    cfg: DetectorTrainConfig,
    search_wh: tuple[int, int],
) -> float:
    """The share of the held-out pictures' robots that weights find, searched whole at
    the deployment's scale and score (IoU 0.5 or more with a box)."""
    from camservo.detect.yolo import YoloDetector  # imports torch

    held_out = set(data.val_groups)
    pictures = [im for im in images if im.group in held_out and im.boxes]
    pictures = pictures[:: max(1, math.ceil(len(pictures) / MAX_CHECKED))]
    detector = YoloDetector(weights, max(search_wh), cfg.conf, cfg.iou)
    robots = found = 0
    for n, im in enumerate(pictures):
        boxes = [d.box for d in detector.detect(Frame(image_bgr=im.load(), t_s=float(n), index=n))]
        robots += len(im.boxes)
        found += sum(any(b.iou(robot) >= 0.5 for b in boxes) for robot in im.boxes)
    return found / robots if robots else 1.0
