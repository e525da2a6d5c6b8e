"""The simulator's stand-in for the person who runs the spin procedure.

It drives the robot to places spread over the camera's view, near and far, and has it
spin on the spot a set number of turns at each, recording everything. It watches the true
yaw to know when the turns are complete, as a person watching the robot would; and it
supplies the two boxes a person would draw on each spin's first and last frame, from the
true box plus a few pixels of noise. No other ground truth reaches the labels.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from camservo.angles import wrap_pi
from camservo.config import write_config, write_json
from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.io.recording import Recording
from camservo.sim.config import SimConfig
from camservo.sim.rooms import get_room
from camservo.sim.session import drive_recorded
from camservo.sim.world import Simulation
from camservo.spin.config import SpinConfig
from camservo.spin.schema import (
    SPINS_FILE,
    SpinAnnotation,
    SpinAnnotations,
    SpinSession,
    SpinSpan,
)
from camservo.types import Box, Frame, Twist

ARRIVED_M = 0.04
TURN_TOLERANCE_RAD = 0.03


def spin_places(area: tuple[float, float, float, float], n: int) -> list[tuple[float, float]]:
    """n floor points spread over the drive area: its four corners, inset, then inner points."""
    x_lo, y_lo, x_hi, y_hi = area
    inset = 0.12
    xs = (x_lo + inset * (x_hi - x_lo), x_hi - inset * (x_hi - x_lo))
    ys = (y_lo + inset * (y_hi - y_lo), y_hi - inset * (y_hi - y_lo))
    # Near left, far right, centre, far left, near right: each drive crosses the view.
    order = [
        (xs[0], ys[0]),
        (xs[1], ys[1]),
        ((x_lo + x_hi) / 2, (y_lo + y_hi) / 2),
        (xs[0], ys[1]),
        (xs[1], ys[0]),
    ]
    rng = np.random.default_rng(len(order))
    while len(order) < n:
        order.append((float(rng.uniform(*xs)), float(rng.uniform(*ys))))
    return order[:n]


class _Operator:
    """A small state machine: turn to the next place, drive there, settle, spin, settle."""

    def __init__(self, sim: Simulation, cfg: SpinConfig) -> None:
        self.sim, self.cfg = sim, cfg
        self.places = spin_places(sim.room.drive_area, cfg.places)
        self.place = 0
        self.mode = "go"
        self.mode_since_s = 0.0
        self.turned_rad = 0.0
        self.last_yaw = sim.state.yaw_rad
        self.spin_started_frame = -1
        self.spin_started_s = 0.0

    def _set(self, mode: str) -> None:
        self.mode, self.mode_since_s = mode, self.sim.t_s

    def step(self, frame_pos: int, spans: list[SpinSpan], t_s: float) -> Twist:
        """The command for the frame just captured; appends to spans when a spin ends."""
        s = self.sim.state
        if self.mode == "go":
            tx, ty = self.places[self.place]
            dist = math.hypot(tx - s.x_m, ty - s.y_m)
            if dist < ARRIVED_M:
                self._set("settle_before")
                return Twist()
            err = float(wrap_pi(math.atan2(ty - s.y_m, tx - s.x_m) - s.yaw_rad))
            if abs(err) > 0.15:
                return Twist(0.0, math.copysign(min(1.2, 3 * abs(err) + 0.2), err))
            return Twist(min(self.cfg.drive_v_mps, 1.5 * dist + 0.05), 2.0 * err)
        if self.mode == "settle_before":
            if t_s - self.mode_since_s >= self.cfg.settle_s:
                self._set("spin")
                self.turned_rad, self.last_yaw = 0.0, s.yaw_rad
                self.spin_started_frame, self.spin_started_s = frame_pos, t_s
                return Twist(0.0, self.cfg.omega_radps)
            return Twist()
        if self.mode == "spin":
            self.turned_rad += float(wrap_pi(s.yaw_rad - self.last_yaw))
            self.last_yaw = s.yaw_rad
            if self.turned_rad >= self.cfg.turns * 2 * math.pi - TURN_TOLERANCE_RAD:
                spans.append(
                    SpinSpan(
                        first_frame=self.spin_started_frame,
                        last_frame=frame_pos,
                        t_first_s=self.spin_started_s,
                        t_last_s=t_s,
                    )
                )
                self._set("settle_after")
                return Twist()
            return Twist(0.0, self.cfg.omega_radps)
        if t_s - self.mode_since_s >= self.cfg.settle_s:  # settle_after
            self.place += 1
            self._set("go" if self.place < len(self.places) else "done")
        return Twist()


def record_spins(sim_config: SimConfig, cfg: SpinConfig, out: Path) -> SpinSession:
    """Run the spin procedure in the simulator and record it to a new bag at out."""
    out = Path(out)
    if out.exists():
        raise CamservoError(f"spin recording {str(out)!r} already exists; use a new deployment")
    out.parent.mkdir(parents=True, exist_ok=True)
    start = spin_places(get_room(sim_config.room).drive_area, cfg.places)[0]
    sim = Simulation(sim_config.model_copy(update={"start_xy_m": start}))
    operator = _Operator(sim, cfg)
    spans: list[SpinSpan] = []
    spin_s = cfg.turns * 2 * math.pi / cfg.omega_radps + 2 * cfg.settle_s + 4.0
    estimate = round(cfg.places * spin_s * sim_config.camera.fps)

    def decide(position: int, frame: Frame) -> Twist | None:
        return None if operator.mode == "done" else operator.step(position, spans, frame.t_s)

    _, interrupted = drive_recorded(
        sim, out, decide, estimate, lambda: f"Spin {len(spans)}/{cfg.places}"
    )
    if interrupted:
        raise CamservoError(f"spin procedure interrupted after {len(spans)} spins; {out} kept")
    session = SpinSession(
        image_wh=(sim_config.camera.width_px, sim_config.camera.height_px),
        commanded_omega_radps=cfg.omega_radps,
        turns=cfg.turns,
        spins=spans,
    )
    write_json(session, out / SPINS_FILE)
    write_config(sim_config, out / "sim_config.yaml")
    return session


def simulated_operator_boxes(
    recording: Path, session: SpinSession, noise_px: float, seed: int = 0
) -> SpinAnnotations:
    """The two boxes a person would draw per spin: the true box plus human-like noise."""
    rng = np.random.default_rng(seed)
    w, h = session.image_wh
    with Recording(recording) as rec:
        truths = rec.truths()
    spins = []
    for i, span in enumerate(session.spins):
        boxes = []
        for frame in (span.first_frame, span.last_frame):
            box = truths[frame].box
            if box is None:
                raise CamservoError(f"spin {i}: the robot is not visible in frame {frame}")
            noisy = np.array(box.xyxy_px) + rng.normal(0.0, noise_px, 4)
            noisy = np.clip(noisy, [0, 0, 0, 0], [w, h, w, h])
            boxes.append(Box.from_xyxy(noisy).xyxy_px)
        spins.append(
            SpinAnnotation(
                first_frame=span.first_frame,
                last_frame=span.last_frame,
                first_box_xyxy_px=boxes[0],
                last_box_xyxy_px=boxes[1],
            )
        )
    return SpinAnnotations(image_wh=session.image_wh, spins=spins)


def spin_in_sim(deploy: Deployment, simulated_operator: bool = True) -> SpinSession:
    """`camservo spin` in the simulator: record the spins and, if asked, draw the boxes."""
    cfg = deploy.load_config()
    session = record_spins(cfg.sim, cfg.spin, deploy.spin_recording)
    if simulated_operator:
        boxes = simulated_operator_boxes(
            deploy.spin_recording, session, cfg.spin.operator_noise_px, cfg.sim.seed
        )
        write_json(boxes, deploy.spin_annotations)
    return session
