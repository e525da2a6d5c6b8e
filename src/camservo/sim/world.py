"""The simulated world: a room, robots driven by Twist commands, and a camera.

The first robot is `config.robot`; `config.others` puts more in the room, each with its
own motion and commands (by name), its own ground truth, and a bumper against the others.

`Simulation` owns the clock. In lockstep each capture advances time by one frame period,
as fast as the machine renders, deterministically for a seed. In real time, captures
follow the wall clock and frames that could not be rendered in time are skipped (the
frame index jumps), as a real camera's would be lost.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cv2
import numpy as np

from camservo.angles import image_heading
from camservo.errors import CamservoError
from camservo.io.base import ClosedOnExit
from camservo.sim._pybullet import pb
from camservo.sim.bodies import SimBody, bumped, gap_m, load_body
from camservo.sim.camera import (
    PinholeCamera,
    add_sensor_noise,
    as_gl_list,
    jpeg_roundtrip,
)
from camservo.sim.config import SimConfig
from camservo.sim.motion import (
    CommandQueue,
    MotionParams,
    SlipProcess,
    UnicycleState,
    step_unicycle,
)
from camservo.sim.passer_by import Crossing, crossing_pose, plan_crossing
from camservo.sim.render import StillCameraRenderer
from camservo.sim.robots import get_robot
from camservo.sim.rooms import WALL_CLEARANCE_M, RoomSpec, get_room
from camservo.sim.scene import (
    actor_pose,
    build_actor,
    build_shell,
    load_prop,
    new_client,
    yaw_quat,
)
from camservo.truth import GroundTruth
from camservo.types import Box, Twist

# The silhouette used for the visible fraction sees this many times the image's extent,
# so a robot half out of view still has its whole outline counted.
SILHOUETTE_MARGIN = 1.6
SILHOUETTE_WIDTH_PX = 256
PASSER_BY_RGB = (110, 60, 40)  # the scripted passer-by's clothes
# The drifting light moves in steps this long: at most 1.4 degrees of azimuth a step in
# every room (20 degrees over a 90 s period).
LIGHT_STEP_S = 1.0


@dataclass(frozen=True)
class Render:
    image_bgr: np.ndarray
    truth: GroundTruth  # the first robot's
    truths: dict[str, GroundTruth]  # every robot's, by name, the first included


class Simulation(ClosedOnExit):
    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.room: RoomSpec = get_room(config.room)
        # Two streams more per extra robot: the first three stay those of one robot alone.
        seeds = np.random.SeedSequence(config.seed).spawn(3 + 2 * len(config.others))
        self._seeds = seeds
        self._noise_rng = np.random.default_rng(seeds[1])
        self.camera = self._make_camera()
        self.params = MotionParams(
            max_v_mps=config.motion.max_v_mps,
            max_omega_radps=config.motion.max_omega_radps,
            max_accel_mps2=config.motion.max_accel_mps2,
            max_alpha_radps2=config.motion.max_alpha_radps2,
            lag_tau_s=config.motion.lag_tau_s,
            slip_std=config.motion.slip_std,
        )
        self.frame_period_s = 1.0 / config.camera.fps
        self.t_s = 0.0
        self._next_index = 0
        self._wall_t0: float | None = None
        self.bodies: list[SimBody] = []
        self.client = -1
        try:
            self._build_world()
        except BaseException:
            self.close()
            raise
        self._place_bodies()

    # ----- construction -------------------------------------------------------------
    def _make_camera(self) -> PinholeCamera:
        cam = self.config.camera
        return PinholeCamera(
            width_px=cam.width_px,
            height_px=cam.height_px,
            hfov_rad=math.radians(cam.hfov_deg),
            eye_m=cam.eye_m or self.room.camera_eye_m,
            target_m=cam.target_m or self.room.camera_target_m,
            k1=cam.distortion_k1,
        )

    def _start_state(
        self, xy_m: tuple[float, float] | None, yaw_deg: float | None, rng: np.random.Generator
    ) -> UnicycleState:
        x_lo, y_lo, x_hi, y_hi = self.room.drive_area
        x, y = xy_m if xy_m is not None else ((x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0)
        if yaw_deg is not None:
            return UnicycleState(x, y, math.radians(yaw_deg))
        yaw = float(rng.uniform(-math.pi, math.pi))
        return UnicycleState(x, y, yaw)

    def _build_world(self) -> None:
        self.client = new_client()
        build_shell(self.client, self.room)
        for prop in self.room.props:
            load_prop(self.client, prop)
        self.actor_paths = self.room.actors if self.config.actors else ()
        self.actor_bodies = [build_actor(self.client, a.clothes_rgb) for a in self.actor_paths]
        passer = self.config.passer_by
        self.passer_body = None if passer is None else build_actor(self.client, PASSER_BY_RGB)
        self.crossing: Crossing | None = None
        self._passer_shown = False
        self.placed_at_s = 0.0  # the passer-by's clock starts when the robot is put down
        cfg = self.config
        self._add_body(
            cfg.robot_name, cfg.robot, cfg.start_xy_m, cfg.start_yaw_deg, cfg.motion.pivot_x_m
        )
        for o in cfg.others:
            self._add_body(o.name, o.robot, o.start_xy_m, o.start_yaw_deg, o.pivot_x_m)
        cam = self.camera
        self._view = as_gl_list(cam.view)
        self._renderer = StillCameraRenderer(self.client, cam, cfg.render_windows)
        moving = [b.main.body for b in self.bodies] + list(self.actor_bodies)
        for body in moving + ([] if self.passer_body is None else [self.passer_body]):
            self._renderer.add_moving(body)
        self._sil_projection = as_gl_list(cam.extended_projection(SILHOUETTE_MARGIN))
        self._sil_size = (
            SILHOUETTE_WIDTH_PX,
            max(1, round(SILHOUETTE_WIDTH_PX * cam.height_px / cam.width_px)),
        )
        # Main-image pixels per silhouette pixel, for comparing the two pixel counts.
        self._sil_pixel_area = (SILHOUETTE_MARGIN * cam.width_px / self._sil_size[0]) ** 2

    def _add_body(
        self,
        name: str,
        model: str,
        xy_m: tuple[float, float] | None,
        yaw_deg: float | None,
        pivot_x_m: float | None,
    ) -> None:
        spec = get_robot(model)
        i = len(self.bodies)
        slip_seed, start_seed = (0, 2) if i == 0 else (1 + 2 * i, 2 + 2 * i)
        body = load_body(
            self.client,
            name,
            spec,
            spec.pivot_x_m if pivot_x_m is None else pivot_x_m,
            self._start_state(xy_m, yaw_deg, np.random.default_rng(self._seeds[start_seed])),
            CommandQueue(self.config.motion.latency_s),
            SlipProcess(np.random.default_rng(self._seeds[slip_seed])),
        )
        self.bodies.append(body)
        for other in self.bodies[:-1]:
            if gap_m(body, other) < 0:
                raise CamservoError(
                    f"sim: robot {body.name} at ({body.state.x_m:g}, {body.state.y_m:g}) m "
                    f"stands on robot {other.name}; put it further away"
                )

    def close(self) -> None:
        for body in self.bodies:
            body.close()
        if self.client >= 0 and pb.isConnected(self.client):
            pb.disconnect(self.client)

    # ----- the robots -----------------------------------------------------------------
    @property
    def robot_names(self) -> list[str]:
        return [b.name for b in self.bodies]

    def body(self, name: str | None = None) -> SimBody:
        """A robot by name; the first robot without one."""
        if name is None:
            return self.bodies[0]
        for b in self.bodies:
            if b.name == name:
                return b
        raise CamservoError(f"sim: no robot named {name!r}; robots: {', '.join(self.robot_names)}")

    @property
    def state(self) -> UnicycleState:
        """The first robot's ground state (others: body(name).state)."""
        return self.bodies[0].state

    def closest_gap_m(self) -> float | None:
        """The smallest distance between two robots' footprints now; None with one robot."""
        gaps = [gap_m(a, b) for i, a in enumerate(self.bodies) for b in self.bodies[i + 1 :]]
        return min(gaps) if gaps else None

    # ----- motion -------------------------------------------------------------------
    def command(self, twist: Twist, robot: str | None = None) -> Twist:
        """Take a command now for a robot (the first by default); returns it after the
        robot's speed limits."""
        sent = twist.clipped(self.params.max_v_mps, self.params.max_omega_radps)
        self.body(robot).commands.push(self.now_s(), sent.v_mps, sent.omega_radps)
        return sent

    def now_s(self) -> float:
        if self.config.clock == "realtime" and self._wall_t0 is not None:
            return max(self.t_s, time.monotonic() - self._wall_t0)
        return self.t_s

    def advance_to(self, t_s: float) -> None:
        span_s = t_s - self.t_s
        n_steps = math.ceil(span_s / self.config.motion.substep_s - 1e-9) if span_s > 0 else 0
        for k in range(n_steps):
            t = self.t_s + span_s * k / n_steps
            dt = span_s / n_steps
            for body in self.bodies:
                v, w = body.commands.active_at(t)
                state = step_unicycle(body.state, v, w, dt, self.params, body.slip.step(dt))
                body.state = self._keep_apart(body, self._keep_inside_walls(state))
        # Set, not accumulated: frame k is at exactly k / fps, with no drift over hours.
        self.t_s = max(self.t_s, t_s)
        self._place_bodies()

    def place_robot(self, x_m: float, y_m: float, yaw_rad: float, robot: str | None = None) -> None:
        """Put a robot (the first by default) down at rest, as a person carrying it to a
        taped mark would."""
        body = self.body(robot)
        body.state = UnicycleState(x_m, y_m, yaw_rad)
        body.commands = CommandQueue(self.config.motion.latency_s)
        if body is self.bodies[0]:
            self.placed_at_s, self.crossing = self.t_s, None
        self._place_bodies()

    def _keep_inside_walls(self, state: UnicycleState) -> UnicycleState:
        c = WALL_CLEARANCE_M
        x = min(max(state.x_m, c), self.room.size_x_m - c)
        y = min(max(state.y_m, c), self.room.size_y_m - c)
        if (x, y) == (state.x_m, state.y_m):
            return state
        # Against a wall the robot stops moving forward, as a bumper would make it.
        return UnicycleState(x, y, state.yaw_rad, 0.0, state.omega_radps)

    def _keep_apart(self, body: SimBody, state: UnicycleState) -> UnicycleState:
        """Against another robot a robot stays where it was and stops moving forward, as
        its bumper would make it; turning on the spot goes on."""
        others = [b for b in self.bodies if b is not body]
        if not others or not bumped(body, state, others):
            return state
        old = body.state
        return UnicycleState(old.x_m, old.y_m, state.yaw_rad, 0.0, state.omega_radps)

    def _place_bodies(self) -> None:
        for body in self.bodies:
            body.place(self.client)
        for body, path in zip(self.actor_bodies, self.actor_paths, strict=True):
            x, y, yaw = actor_pose(path, self.t_s)
            pb.resetBasePositionAndOrientation(
                body, (x, y, 0.0), yaw_quat(yaw), physicsClientId=self.client
            )
        self._place_passer_by()

    def _place_passer_by(self) -> None:
        cfg = self.config.passer_by
        if cfg is None or self.passer_body is None:
            return
        if self.crossing is None and self.t_s >= self.placed_at_s + cfg.at_s:
            eye = self.config.camera.eye_m or self.room.camera_eye_m
            robot_xy = (self.state.x_m, self.state.y_m)
            self.crossing = plan_crossing(cfg, robot_xy, (eye[0], eye[1]), self.t_s)
        pose = None if self.crossing is None else crossing_pose(self.crossing, self.t_s)
        self._passer_shown = pose is not None
        # Out of the room: under the floor, where no ray reaches.
        x, y, yaw = pose if pose is not None else (0.0, 0.0, 0.0)
        z = 0.0 if pose is not None else -10.0
        pb.resetBasePositionAndOrientation(
            self.passer_body, (x, y, z), yaw_quat(yaw), physicsClientId=self.client
        )

    # ----- capture ------------------------------------------------------------------
    def capture(self) -> tuple[int, Render]:
        """Advance the clock to the next frame and render it: (frame index, render)."""
        if self.config.clock == "realtime":
            index = self._wait_for_next_frame()
        else:
            index = self._next_index
        self._next_index = index + 1
        self.advance_to(index * self.frame_period_s)
        return index, self.render(index)

    def _wait_for_next_frame(self) -> int:
        now = time.monotonic()
        if self._wall_t0 is None:
            self._wall_t0 = now
        elapsed = now - self._wall_t0
        index = max(self._next_index, math.ceil(elapsed / self.frame_period_s - 1e-9))
        delay = self._wall_t0 + index * self.frame_period_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        return index

    def _lighting(self) -> dict[str, object]:
        light = self.room.lighting
        drift = 1.0 if self.config.lighting_drift else 0.0
        # The light steps, so that the still room is rendered once a step, not each frame.
        t_s = math.floor(self.t_s / LIGHT_STEP_S) * LIGHT_STEP_S
        phase = 2.0 * math.pi * t_s / light.drift_period_s
        az = math.radians(light.azimuth_deg + drift * light.drift_azimuth_deg * math.sin(phase))
        el = math.radians(light.elevation_deg)
        direction = [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
        return {
            "lightDirection": direction,
            "lightColor": list(light.colour),
            "lightAmbientCoeff": light.ambient,
            "lightDiffuseCoeff": light.diffuse,
            "lightSpecularCoeff": light.specular,
            "shadow": 0,
        }

    def _exposure(self) -> float:
        light = self.room.lighting
        drift = light.drift_exposure if self.config.lighting_drift else 0.0
        phase = 2.0 * math.pi * self.t_s / (0.7 * light.drift_period_s)
        return light.exposure * (1.0 + drift * math.sin(phase + 1.0))

    def render(self, index: int) -> Render:
        cam = self.camera
        shown = {b.main.body for b in self.bodies} | set(self.actor_bodies)
        if self.passer_body is not None and self._passer_shown:
            shown.add(self.passer_body)
        rgba, seg = self._renderer.frame(self._lighting(), shown)
        image = cam.distort_image(_exposed_bgr(rgba, self._exposure()))
        image = add_sensor_noise(image, self.config.camera.noise_std_dn, self._noise_rng)
        if self.config.camera.jpeg_quality is not None:
            image = jpeg_roundtrip(image, self.config.camera.jpeg_quality)
        truths = {b.name: self._truth(index, b, seg == b.main.body) for b in self.bodies}
        return Render(np.ascontiguousarray(image), truths[self.bodies[0].name], truths)

    # ----- ground truth (evaluation only) -------------------------------------------
    def _truth(self, index: int, body: SimBody, robot_mask: np.ndarray) -> GroundTruth:
        s = body.state
        visible_px = int(robot_mask.sum())
        mask = self.camera.distort_image(robot_mask.astype(np.uint8), nearest=True)
        return GroundTruth(
            frame_index=index,
            t_s=self.t_s,
            x_m=s.x_m,
            y_m=s.y_m,
            yaw_rad=s.yaw_rad,
            phi_image_rad=self.true_image_heading(body.name),
            box=_mask_box(mask),
            visible_fraction=self._visible_fraction(body, visible_px),
        )

    def true_image_heading(self, robot: str | None = None) -> float:
        """Angle of the projection of a robot's forward vector at its ground contact."""
        s = self.body(robot).state
        ahead_m = 0.05
        pts = np.array(
            [
                [s.x_m, s.y_m, 0.0],
                [s.x_m + ahead_m * math.cos(s.yaw_rad), s.y_m + ahead_m * math.sin(s.yaw_rad), 0.0],
            ]
        )
        uv, _ = self.camera.project(pts)
        return image_heading(uv[0, 0], uv[0, 1], uv[1, 0], uv[1, 1])

    def _visible_fraction(self, body: SimBody, visible_px: int) -> float:
        w, h = self._sil_size
        _, _, _, _, seg = pb.getCameraImage(
            w,
            h,
            self._view,
            self._sil_projection,
            renderer=pb.ER_TINY_RENDERER,
            physicsClientId=body.silhouette_client,
        )
        whole_px = float(np.count_nonzero(np.asarray(seg) == body.silhouette.body))
        if whole_px == 0:
            return 0.0
        return float(min(1.0, visible_px / (whole_px * self._sil_pixel_area)))


def _exposed_bgr(rgba: np.ndarray, exposure: float) -> np.ndarray:
    """BGR of a render at an exposure: level * exposure, clipped and truncated to 8 bits."""
    lut = (np.arange(256, dtype=np.float32) * exposure).clip(0, 255).astype(np.uint8)
    return cv2.LUT(cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGR), lut)


def _mask_box(mask: np.ndarray) -> Box | None:
    """Tight box of a mask's set pixels, edges on pixel boundaries; None if empty."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return Box(float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))
