"""The simulated camera: a pinhole on a tripod, optional barrel distortion, noise and JPEG.

The matrices follow OpenGL's conventions, which PyBullet's renderer takes, and the same
matrices project points for ground truth, so the truth matches the rendered pixels. The
pipeline never sees any of this: it only gets images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from camservo.io.recording_format import encode_jpeg


def look_at(eye_m: np.ndarray, target_m: np.ndarray, up: np.ndarray) -> np.ndarray:
    """OpenGL view matrix (world to camera, camera looking down its -z)."""
    f = target_m - eye_m
    f = f / np.linalg.norm(f)
    s = np.cross(f, up)
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye_m
    return view


def perspective(vfov_rad: float, aspect: float, near_m: float, far_m: float) -> np.ndarray:
    t = 1.0 / math.tan(vfov_rad / 2.0)
    proj = np.zeros((4, 4))
    proj[0, 0] = t / aspect
    proj[1, 1] = t
    proj[2, 2] = (far_m + near_m) / (near_m - far_m)
    proj[2, 3] = 2.0 * far_m * near_m / (near_m - far_m)
    proj[3, 2] = -1.0
    return proj


def frustum(
    left: float, right: float, bottom: float, top: float, near_m: float, far_m: float
) -> np.ndarray:
    """OpenGL off-axis projection (glFrustum), for canvases larger than the image."""
    proj = np.zeros((4, 4))
    proj[0, 0] = 2 * near_m / (right - left)
    proj[0, 2] = (right + left) / (right - left)
    proj[1, 1] = 2 * near_m / (top - bottom)
    proj[1, 2] = (top + bottom) / (top - bottom)
    proj[2, 2] = (far_m + near_m) / (near_m - far_m)
    proj[2, 3] = 2.0 * far_m * near_m / (near_m - far_m)
    proj[3, 2] = -1.0
    return proj


def as_gl_list(matrix: np.ndarray) -> list[float]:
    """A 4x4 matrix as the column-major flat list PyBullet expects."""
    return [float(x) for x in matrix.flatten(order="F")]


@dataclass(frozen=True)
class PinholeCamera:
    width_px: int
    height_px: int
    hfov_rad: float
    eye_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    k1: float = 0.0
    near_m: float = 0.05
    far_m: float = 60.0

    @property
    def vfov_rad(self) -> float:
        return 2.0 * math.atan(math.tan(self.hfov_rad / 2.0) * self.height_px / self.width_px)

    @property
    def focal_px(self) -> float:
        return (self.width_px / 2.0) / math.tan(self.hfov_rad / 2.0)

    @cached_property
    def view(self) -> np.ndarray:
        return look_at(np.array(self.eye_m), np.array(self.target_m), np.array([0.0, 0.0, 1.0]))

    @cached_property
    def projection(self) -> np.ndarray:
        aspect = self.width_px / self.height_px
        return perspective(self.vfov_rad, aspect, self.near_m, self.far_m)

    def extended_projection(self, margin: float) -> np.ndarray:
        """A projection that sees `margin` times the image's extent in each direction."""
        half_w = self.near_m * math.tan(self.hfov_rad / 2.0) * margin
        half_h = self.near_m * math.tan(self.vfov_rad / 2.0) * margin
        return frustum(-half_w, half_w, -half_h, half_h, self.near_m, self.far_m)

    def project_undistorted(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of world points (N, 3), before lens distortion, and in-front flags."""
        pts = np.atleast_2d(np.asarray(points_m, dtype=float))
        homo = np.hstack([pts, np.ones((len(pts), 1))])
        clip = (self.projection @ self.view @ homo.T).T
        w = clip[:, 3]
        in_front = w > 1e-9
        ndc = clip[:, :2] / np.where(in_front, w, 1.0)[:, None]
        uv = np.empty((len(pts), 2))
        uv[:, 0] = (ndc[:, 0] + 1.0) * 0.5 * self.width_px
        uv[:, 1] = (1.0 - ndc[:, 1]) * 0.5 * self.height_px
        return uv, in_front

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of world points (N, 3) as they appear in the output image."""
        uv, in_front = self.project_undistorted(points_m)
        return self.distort_points(uv), in_front

    # Distortion model: a distorted pixel at normalised radius r_d shows the undistorted
    # point at r_u = r_d * (1 + k1 * r_d^2); k1 > 0 is barrel distortion.
    def _normalise(self, uv: np.ndarray) -> np.ndarray:
        centre = np.array([self.width_px / 2.0, self.height_px / 2.0])
        return (uv - centre) / self.focal_px

    def _denormalise(self, xy: np.ndarray) -> np.ndarray:
        centre = np.array([self.width_px / 2.0, self.height_px / 2.0])
        return xy * self.focal_px + centre

    def distort_points(self, uv_undistorted: np.ndarray) -> np.ndarray:
        if self.k1 == 0.0:
            return uv_undistorted
        xy_u = self._normalise(uv_undistorted)
        r_u = np.linalg.norm(xy_u, axis=1)
        r_d = r_u.copy()
        for _ in range(20):  # Newton on r_d + k1 r_d^3 - r_u = 0; converges in a few steps.
            r_d -= (r_d + self.k1 * r_d**3 - r_u) / (1.0 + 3.0 * self.k1 * r_d**2)
        scale = np.where(r_u > 1e-12, r_d / np.maximum(r_u, 1e-12), 1.0)
        return self._denormalise(xy_u * scale[:, None])

    @cached_property
    def distortion_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """cv2.remap maps from each output (distorted) pixel to its undistorted source."""
        vv, uu = np.mgrid[0 : self.height_px, 0 : self.width_px].astype(np.float64)
        uv = np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], axis=1)
        xy_d = self._normalise(uv)
        r2 = np.sum(xy_d**2, axis=1, keepdims=True)
        src = self._denormalise(xy_d * (1.0 + self.k1 * r2)) - 0.5
        shape = (self.height_px, self.width_px)
        return (
            src[:, 0].reshape(shape).astype(np.float32),
            src[:, 1].reshape(shape).astype(np.float32),
        )

    def distort_image(self, image: np.ndarray, nearest: bool = False) -> np.ndarray:
        if self.k1 == 0.0:
            return image
        map_u, map_v = self.distortion_maps
        interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
        return cv2.remap(image, map_u, map_v, interp, borderMode=cv2.BORDER_REPLICATE)


def add_sensor_noise(image: np.ndarray, std_dn: float, rng: np.random.Generator) -> np.ndarray:
    if std_dn <= 0:
        return image
    noisy = image.astype(np.float32) + rng.normal(0.0, std_dn, image.shape).astype(np.float32)
    return noisy.clip(0, 255).astype(np.uint8)


def jpeg_roundtrip(image_bgr: np.ndarray, quality: int) -> np.ndarray:
    return cv2.imdecode(encode_jpeg(image_bgr, int(quality)), cv2.IMREAD_COLOR)
