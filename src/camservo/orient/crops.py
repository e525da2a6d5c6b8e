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
_JPEG_BLOCK_PX = 16  # a 4:2:0 JPEG's coding unit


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


def jpeg_square_crop(
    image_bgr: np.ndarray, box: Box, margin: float, size_px: int, quality: int
) -> np.ndarray:
    """square_crop of the picture as a JPEG of this quality would hold it.

    Only the part around the box goes through the codec, cut on the 16 px grid of the
    whole frame's JPEG blocks so that it is coded in the blocks a recorder's would be.
    """
    side = max(box.width_px, box.height_px) * (1.0 + 2.0 * margin)
    cu, cv = box.centre_px
    reach = side / 2 + _JPEG_BLOCK_PX
    h, w = image_bgr.shape[:2]
    x0 = max(0, int((cu - reach) // _JPEG_BLOCK_PX) * _JPEG_BLOCK_PX)
    y0 = max(0, int((cv - reach) // _JPEG_BLOCK_PX) * _JPEG_BLOCK_PX)
    x1 = min(w, int(np.ceil(cu + reach)))
    y1 = min(h, int(np.ceil(cv + reach)))
    if x1 <= x0 or y1 <= y0:  # a box outside the picture: nothing to code
        return square_crop(image_bgr, box, margin, size_px)
    ok, coded = cv2.imencode(
        ".jpg", image_bgr[y0:y1, x0:x1], [cv2.IMWRITE_JPEG_QUALITY, int(quality)]
    )
    part = cv2.imdecode(coded, cv2.IMREAD_COLOR) if ok else image_bgr[y0:y1, x0:x1]
    shifted = Box(box.u1 - x0, box.v1 - y0, box.u2 - x0, box.v2 - y0)
    return square_crop(part, shifted, margin, size_px)


def to_network_input(crops_bgr: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 BGR crops to (N, 3, H, W) float32, RGB, ImageNet-normalised."""
    rgb = crops_bgr[..., ::-1].astype(np.float32) / 255.0
    return np.ascontiguousarray(
        ((rgb - IMAGENET_MEAN_RGB) / IMAGENET_STD_RGB).transpose(0, 3, 1, 2)
    )
