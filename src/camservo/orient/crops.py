"""The network's input: the detector's box, enlarged, cropped square, resized, normalised.

One function serves training and inference, so the two never disagree on what the
network sees.
"""

from __future__ import annotations

import cv2
import numpy as np

from camservo.types import Box

IMAGENET_MEAN_RGB = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD_RGB = np.array([0.229, 0.224, 0.225], dtype=np.float32)


def square_crop(image_bgr: np.ndarray, box: Box, margin: float, size_px: int) -> np.ndarray:
    """(size, size, 3) uint8 BGR: a square around the box's centre, side max(w, h) * (1 + 2m).

    Parts outside the image are filled by replicating the border, so a robot at the edge
    still gets a centred crop.
    """
    side = max(box.width_px, box.height_px) * (1.0 + 2.0 * margin)
    cu, cv = box.centre_px
    scale = size_px / side
    # One affine warp crops, pads and resizes without an intermediate copy.
    matrix = np.array(
        [[scale, 0.0, size_px / 2 - scale * cu], [0.0, scale, size_px / 2 - scale * cv]]
    )
    return cv2.warpAffine(
        image_bgr, matrix, (size_px, size_px), flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REPLICATE
    )


def to_network_input(crops_bgr: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 BGR crops to (N, 3, H, W) float32, RGB, ImageNet-normalised."""
    rgb = crops_bgr[..., ::-1].astype(np.float32) / 255.0
    return np.ascontiguousarray(
        ((rgb - IMAGENET_MEAN_RGB) / IMAGENET_STD_RGB).transpose(0, 3, 1, 2)
    )
