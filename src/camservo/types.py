"""The neutral data types that cross every interface (DESIGN.md section 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from camservo.angles import wrap_2pi


def _require_finite(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{owner}.{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class Frame:
    """One camera image with its capture time.

    image_bgr: (H, W, 3) uint8 in OpenCV's BGR order, as every camera here delivers it.
    t_s: capture time in seconds on the source's monotonic clock.
    index: the source's frame counter; gaps mean dropped frames.
    """

    image_bgr: np.ndarray = field(repr=False)
    t_s: float
    index: int

    def __post_init__(self) -> None:
        img = self.image_bgr
        if not isinstance(img, np.ndarray) or img.ndim != 3 or img.shape[2] != 3:
            shape = getattr(img, "shape", None)
            raise ValueError(f"Frame.image_bgr must have shape (H, W, 3), got {shape}")
        if img.dtype != np.uint8:
            raise ValueError(f"Frame.image_bgr must be uint8, got {img.dtype}")
        _require_finite("Frame", t_s=self.t_s)
        if self.index < 0:
            raise ValueError(f"Frame.index must be >= 0, got {self.index}")

    @property
    def size_wh(self) -> tuple[int, int]:
        return int(self.image_bgr.shape[1]), int(self.image_bgr.shape[0])


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in pixels: (u1, v1) top-left, (u2, v2) bottom-right."""

    u1: float
    v1: float
    u2: float
    v2: float

    def __post_init__(self) -> None:
        _require_finite("Box", u1=self.u1, v1=self.v1, u2=self.u2, v2=self.v2)
        if not (self.u1 < self.u2 and self.v1 < self.v2):
            raise ValueError(f"Box needs u1 < u2 and v1 < v2, got {self.xyxy_px}")

    @classmethod
    def from_xyxy(cls, xyxy_px: tuple[float, float, float, float] | np.ndarray) -> Box:
        u1, v1, u2, v2 = (float(x) for x in xyxy_px)
        return cls(u1, v1, u2, v2)

    @property
    def xyxy_px(self) -> tuple[float, float, float, float]:
        return (self.u1, self.v1, self.u2, self.v2)

    @property
    def centre_px(self) -> tuple[float, float]:
        return ((self.u1 + self.u2) / 2.0, (self.v1 + self.v2) / 2.0)

    @property
    def bottom_centre_px(self) -> tuple[float, float]:
        return ((self.u1 + self.u2) / 2.0, self.v2)

    @property
    def width_px(self) -> float:
        return self.u2 - self.u1

    @property
    def height_px(self) -> float:
        return self.v2 - self.v1

    @property
    def area_px2(self) -> float:
        return self.width_px * self.height_px

    def iou(self, other: Box) -> float:
        iw = min(self.u2, other.u2) - max(self.u1, other.u1)
        ih = min(self.v2, other.v2) - max(self.v1, other.v1)
        if iw <= 0 or ih <= 0:
            return 0.0
        inter = iw * ih
        return inter / (self.area_px2 + other.area_px2 - inter)

    def clipped(self, size_wh: tuple[int, int]) -> Box | None:
        """This box clipped to an image of size_wh, or None when nothing is left."""
        w, h = size_wh
        u1, v1 = max(self.u1, 0.0), max(self.v1, 0.0)
        u2, v2 = min(self.u2, float(w)), min(self.v2, float(h))
        if u1 >= u2 or v1 >= v2:
            return None
        return Box(u1, v1, u2, v2)


@dataclass(frozen=True)
class RobotPose:
    """The robot as seen in one frame: image position, image heading, box and confidences.

    (u_px, v_px) is the point of the box that stands for the robot; phi_rad is the image
    heading in [0, 2*pi) (DESIGN.md section 2).
    """

    u_px: float
    v_px: float
    phi_rad: float
    box: Box
    t_s: float
    detection_score: float = 1.0
    heading_confidence: float = 1.0

    def __post_init__(self) -> None:
        _require_finite(
            "RobotPose",
            u_px=self.u_px,
            v_px=self.v_px,
            phi_rad=self.phi_rad,
            t_s=self.t_s,
            detection_score=self.detection_score,
            heading_confidence=self.heading_confidence,
        )
        object.__setattr__(self, "phi_rad", float(wrap_2pi(self.phi_rad)))


@dataclass(frozen=True)
class Twist:
    """A velocity command with ROS 2 Twist semantics.

    v_mps: linear.x, forward speed in m/s. omega_radps: angular.z in rad/s, positive
    counter-clockwise seen from above.
    """

    v_mps: float = 0.0
    omega_radps: float = 0.0

    def __post_init__(self) -> None:
        _require_finite("Twist", v_mps=self.v_mps, omega_radps=self.omega_radps)

    @property
    def is_zero(self) -> bool:
        return self.v_mps == 0.0 and self.omega_radps == 0.0

    def clipped(self, max_v_mps: float, max_omega_radps: float) -> Twist:
        return Twist(
            float(np.clip(self.v_mps, -max_v_mps, max_v_mps)),
            float(np.clip(self.omega_radps, -max_omega_radps, max_omega_radps)),
        )


STOP = Twist(0.0, 0.0)
