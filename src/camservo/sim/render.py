"""Frames of the still camera, rendered only where something moves.

The camera never moves and the room is still but for its robots and people, so a frame
is the still room plus what lies in windows around the moving bodies. The still room is
rendered once per lighting state (moving bodies set beyond the far plane), and each frame
renders only those windows, every body in them, through off-axis frustums that put each
pixel where the whole-frame render would: the two agree but for a few texels (tests/sim/
test_render.py). At 640x480 a frame costs 3 to 7 times less (benchmarks/sim_render.py).

A window is a body's bounding box projected and padded. Should a body's pixels still touch
a window's edge (a mesh reaching past its collision boxes, say), the window grows and is
rendered again, and after a few tries the whole frame is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camservo.sim._pybullet import pb
from camservo.sim.camera import PinholeCamera, as_gl_list, frustum

FAR_AWAY_M = 1.0e4  # beyond any far plane: a body set here draws nothing
WINDOW_PAD_PX = 4
WINDOW_PAD_FRACTION = 0.1
GROW_TRIES = 3
# Windows covering more of the frame than this are rendered as the whole frame instead.
WHOLE_FRAME_FRACTION = 0.6

Window = tuple[int, int, int, int]  # x0, y0, x1, y1 in pixels, end exclusive


@dataclass
class MovingBody:
    body: int
    corners_local_m: np.ndarray  # (8, 3): its bounding box in its base (centre of mass) frame


def _box_corners(half: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box of these half extents about the origin."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return signs * half


def _shape_half_extents(geom: int, dims: tuple[float, ...]) -> np.ndarray | None:
    """Half extents of a box about a visual shape, in the shape's frame; None: a mesh."""
    if geom == pb.GEOM_BOX:
        return np.array(dims[:3]) / 2.0
    if geom == pb.GEOM_SPHERE:
        return np.full(3, dims[0])
    if geom == pb.GEOM_CYLINDER:
        return np.array([dims[1], dims[1], dims[0] / 2.0])
    if geom == pb.GEOM_CAPSULE:
        return np.array([dims[1], dims[1], dims[0] / 2.0 + dims[1]])
    return None


def _link_frame(cid: int, body: int, link: int) -> tuple[np.ndarray, np.ndarray]:
    """A link's URDF frame in the world, where its visual shapes are placed."""
    if link < 0:
        # The base's pose is its centre of mass: back off the inertial origin.
        com_pos, com_orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        info = pb.getDynamicsInfo(body, -1, physicsClientId=cid)
        inv_pos, inv_orn = pb.invertTransform(info[3], info[4])
        pos, orn = pb.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
    else:
        state = pb.getLinkState(body, link, physicsClientId=cid)
        pos, orn = state[4], state[5]
    return np.array(pos), _rotation(orn)


def _rotation(quaternion: tuple[float, ...]) -> np.ndarray:
    return np.array(pb.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


def body_bounds(cid: int, body: int) -> MovingBody:
    """A body's bounding box in its base frame: its visual primitives' boxes, and the
    collision boxes of links drawn by meshes (or not described)."""
    points: list[np.ndarray] = []
    drawn: set[int] = set()
    for shape in pb.getVisualShapeData(body, physicsClientId=cid):
        link, geom, dims, local_pos, local_orn = shape[1], shape[2], shape[3], shape[5], shape[6]
        half = _shape_half_extents(geom, dims)
        if half is None:
            continue
        pos, rot = _link_frame(cid, body, link)
        shape_rot = rot @ _rotation(local_orn)
        points += list(_box_corners(half) @ shape_rot.T + (pos + rot @ np.array(local_pos)))
        drawn.add(link)
    for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
        lo, hi = (np.array(p) for p in pb.getAABB(body, link, physicsClientId=cid))
        if link not in drawn and np.any(hi - lo > 1e-9):
            points += list(_box_corners((hi - lo) / 2.0) + (hi + lo) / 2.0)
    com_pos, com_orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
    base_pos, base_rot = np.array(com_pos), _rotation(com_orn)
    world = np.array(points) if points else base_pos[None, :]
    # Into the base frame, where the box stays the body's as it moves.
    local = (world - base_pos) @ base_rot
    lo, hi = local.min(axis=0), local.max(axis=0)
    return MovingBody(body, _box_corners((hi - lo) / 2.0) + (hi + lo) / 2.0)


class StillCameraRenderer:
    """RGBA and segmentation frames of one PyBullet world seen by a fixed camera."""

    def __init__(self, cid: int, camera: PinholeCamera, windows: bool = True) -> None:
        self.cid = cid
        self.camera = camera
        self.windows = windows
        self._view = as_gl_list(camera.view)
        self._projection = as_gl_list(camera.projection)
        self._moving: list[MovingBody] = []
        self._still: tuple[np.ndarray, np.ndarray] | None = None
        self._still_light: dict[str, object] | None = None

    def add_moving(self, body: int) -> None:
        """A body that moves between frames (kept out of the still room)."""
        self._moving.append(body_bounds(self.cid, body))
        self._still = None

    def frame(self, light: dict[str, object], shown: set[int]) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 4) RGBA and (H, W) object ids now; `shown`: the moving bodies that may be
        in view (the others are out of the room and need no window)."""
        if not self.windows:
            return self._render(None, light)
        windows = self._windows([m for m in self._moving if m.body in shown])
        if windows is None:
            return self._render(None, light)
        rgba, seg = (a.copy() for a in self._still_room(light))
        for window, ids in windows:
            got = self._render_window(window, ids, light)
            if got is None:
                return self._render(None, light)
            (x0, y0, x1, y1), w_rgba, w_seg = got
            rgba[y0:y1, x0:x1], seg[y0:y1, x0:x1] = w_rgba, w_seg
        return rgba, seg

    # ----- the still room --------------------------------------------------------------
    def _still_room(self, light: dict[str, object]) -> tuple[np.ndarray, np.ndarray]:
        if self._still is None or self._still_light != light:
            poses = [
                pb.getBasePositionAndOrientation(m.body, physicsClientId=self.cid)
                for m in self._moving
            ]
            away = (FAR_AWAY_M, FAR_AWAY_M, FAR_AWAY_M)
            try:
                for m in self._moving:
                    pb.resetBasePositionAndOrientation(
                        m.body, away, (0, 0, 0, 1), physicsClientId=self.cid
                    )
                self._still = self._render(None, light)
            finally:
                for m, (pos, orn) in zip(self._moving, poses, strict=True):
                    pb.resetBasePositionAndOrientation(m.body, pos, orn, physicsClientId=self.cid)
            self._still_light = dict(light)
        return self._still

    # ----- windows ----------------------------------------------------------------------
    def _windows(self, bodies: list[MovingBody]) -> list[tuple[Window, set[int]]] | None:
        """Padded windows about the bodies, overlapping ones merged; None when the whole
        frame is cheaper or a body reaches behind the camera."""
        found: list[tuple[Window, set[int]]] = []
        for m in bodies:
            window = self._project(m)
            if window is False:
                return None
            if window is not None:
                found.append((window, {m.body}))
        merged = _merge(found)
        cam = self.camera
        area = sum((x1 - x0) * (y1 - y0) for (x0, y0, x1, y1), _ in merged)
        if area > WHOLE_FRAME_FRACTION * cam.width_px * cam.height_px:
            return None
        return merged

    def _project(self, m: MovingBody) -> Window | bool | None:
        """The body's padded window; None off-screen; False if it reaches behind the camera."""
        pos, orn = pb.getBasePositionAndOrientation(m.body, physicsClientId=self.cid)
        rot = _rotation(orn)
        uv, in_front = self.camera.project_undistorted(m.corners_local_m @ rot.T + pos)
        if not in_front.all():
            return False
        (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
        pad_u = WINDOW_PAD_PX + WINDOW_PAD_FRACTION * (u1 - u0)
        pad_v = WINDOW_PAD_PX + WINDOW_PAD_FRACTION * (v1 - v0)
        return self._clip((u0 - pad_u, v0 - pad_v, u1 + pad_u, v1 + pad_v))

    def _clip(self, box: tuple[float, float, float, float]) -> Window | None:
        w, h = self.camera.width_px, self.camera.height_px
        x0, y0 = max(0, math.floor(box[0])), max(0, math.floor(box[1]))
        x1, y1 = min(w, math.ceil(box[2])), min(h, math.ceil(box[3]))
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def _render_window(
        self, window: Window, ids: set[int], light: dict[str, object]
    ) -> tuple[Window, np.ndarray, np.ndarray] | None:
        """The window rendered, grown while its bodies touch its edges; None if they
        still do after a few tries."""
        for _ in range(GROW_TRIES):
            rgba, seg = self._render(window, light)
            if not self._touches_edge(window, seg, ids):
                return window, rgba, seg
            x0, y0, x1, y1 = window
            dw, dh = x1 - x0, y1 - y0
            grown = self._clip((x0 - dw, y0 - dh, x1 + dw, y1 + dh))
            assert grown is not None  # it holds the window itself
            window = grown
        return None

    def _touches_edge(self, window: Window, seg: np.ndarray, ids: set[int]) -> bool:
        """Whether the bodies show on an edge of the window that is not the frame's."""
        x0, y0, x1, y1 = window
        edges = []
        if y0 > 0:
            edges.append(seg[0, :])
        if y1 < self.camera.height_px:
            edges.append(seg[-1, :])
        if x0 > 0:
            edges.append(seg[:, 0])
        if x1 < self.camera.width_px:
            edges.append(seg[:, -1])
        wanted = np.fromiter(ids, dtype=np.int64)
        return any(np.isin(edge, wanted).any() for edge in edges)

    def _render(
        self, window: Window | None, light: dict[str, object]
    ) -> tuple[np.ndarray, np.ndarray]:
        cam = self.camera
        if window is None:
            window, projection = (0, 0, cam.width_px, cam.height_px), self._projection
        else:
            projection = as_gl_list(self._window_projection(window))
        x0, y0, x1, y1 = window
        w, h = x1 - x0, y1 - y0
        _, _, rgba, _, seg = pb.getCameraImage(
            w,
            h,
            self._view,
            projection,
            renderer=pb.ER_TINY_RENDERER,
            physicsClientId=self.cid,
            **light,
        )
        return np.asarray(rgba, np.uint8).reshape(h, w, 4), np.asarray(seg).reshape(h, w)

    def _window_projection(self, window: Window) -> np.ndarray:
        """The off-axis frustum whose image is exactly these pixels of the whole frame."""
        cam = self.camera
        half_w = cam.near_m * math.tan(cam.hfov_rad / 2.0)
        half_h = cam.near_m * math.tan(cam.vfov_rad / 2.0)
        px_w, px_h = 2.0 * half_w / cam.width_px, 2.0 * half_h / cam.height_px
        x0, y0, x1, y1 = window
        return frustum(
            -half_w + x0 * px_w,
            -half_w + x1 * px_w,
            half_h - y1 * px_h,
            half_h - y0 * px_h,
            cam.near_m,
            cam.far_m,
        )


def _merge(windows: list[tuple[Window, set[int]]]) -> list[tuple[Window, set[int]]]:
    """Overlapping windows joined into their bounding window, until none overlap."""
    out = list(windows)
    while (pair := _overlapping_pair([w for w, _ in out])) is not None:
        i, j = pair
        (a, ids_a), (b, ids_b) = out[i], out.pop(j)
        joined = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
        out[i] = (joined, ids_a | ids_b)
    return out


def _overlapping_pair(windows: list[Window]) -> tuple[int, int] | None:
    for i, a in enumerate(windows):
        for j in range(i + 1, len(windows)):
            b = windows[j]
            if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                return i, j
    return None
