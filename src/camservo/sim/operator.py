"""The simulated operator: the person who runs the steps, played by the simulator.

It carries the robot to places spread over the camera's view, near and far, and watches
the true yaw to say when a spin has made its turns, as a person watching the robot would;
it draws the two boxes per spin a person would, from the true box plus a few pixels of
noise; it draws the geofence (the room's drive area as seen by the camera), tapes a U
track and reads the detected box at its corners for the path (the paper's procedure),
puts the robot at the track's start, and measures the run on the floor. It is the only
operator that reads ground truth; none of it reaches the labels but the drawn boxes.
"""

from __future__ import annotations

import json
import math

import numpy as np

from camservo.angles import wrap_pi
from camservo.config import load_json, write_json
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, ignore
from camservo.io.devices import Operator
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths
from camservo.sim.camera import PinholeCamera
from camservo.sim.rooms import RoomSpec
from camservo.sim.tape import (
    TrackRun,
    measure_on_track,
    path_from_taped_corners,
    taped_track,
    yaw_towards,
)
from camservo.sim.world import Simulation
from camservo.spin.schema import (
    SPINS_FILE,
    DrawnBox,
    SpinAnnotation,
    SpinAnnotations,
    SpinSession,
)
from camservo.types import Box
from camservo.wander.geofence import Geofence

TURN_TOLERANCE_RAD = 0.03
TAPED_CORNERS_FILE = "taped_corners_m.json"  # beside the path, to score runs on the floor


def spin_places(area: tuple[float, float, float, float], n: int) -> list[tuple[float, float]]:
    """n floor points spread over the drive area: its four corners, inset, then inner points."""
    x_lo, y_lo, x_hi, y_hi = area
    inset = 0.12
    xs = (x_lo + inset * (x_hi - x_lo), x_hi - inset * (x_hi - x_lo))
    ys = (y_lo + inset * (y_hi - y_lo), y_hi - inset * (y_hi - y_lo))
    # Near left, far right, centre, far left, near right: each move crosses the view.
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


def drive_area_geofence(room: RoomSpec, camera: PinholeCamera, inset: float = 0.05) -> Geofence:
    """The drive area's floor corners, shrunk by `inset` of its size, projected to the image.

    A person would click about these points on the picture; the simulator can place them
    exactly because it knows the camera. Only the polygon reaches the pipeline.
    """
    x_lo, y_lo, x_hi, y_hi = room.drive_area
    dx, dy = inset * (x_hi - x_lo), inset * (y_hi - y_lo)
    corners = np.array(
        [
            [x_lo + dx, y_lo + dy, 0],
            [x_hi - dx, y_lo + dy, 0],
            [x_hi - dx, y_hi - dy, 0],
            [x_lo + dx, y_hi - dy, 0],
        ]
    )
    uv, _ = camera.project(corners)
    w, h = camera.width_px, camera.height_px
    uv = np.clip(uv, [0, 0], [w, h])
    return Geofence(image_wh=(w, h), polygon_px=[(float(u), float(v)) for u, v in uv])


# A person draws the robot where it stands; when someone hides it in the frame asked
# for, they draw it as it shows in the nearest frame where it stood in the same pose
# (within these): the still moments either side of a spin, or a full turn before.
SAME_POSE_M, SAME_POSE_RAD = 0.02, math.radians(5.0)
WHOLE_ENOUGH = 0.9


def _drawable_box(truths: list, frame: int) -> Box | None:
    """The box a person draws for the robot at frame: its true box, or if someone hides
    part of it there, its box in the nearest frame in time where it stood the same."""
    here = truths[frame]
    if here.box is not None and here.visible_fraction >= WHOLE_ENOUGH:
        return here.box
    for k in sorted(range(len(truths)), key=lambda k: abs(k - frame)):
        t = truths[k]
        seen = t.box is not None and t.visible_fraction >= WHOLE_ENOUGH
        same = math.hypot(t.x_m - here.x_m, t.y_m - here.y_m) <= SAME_POSE_M
        if seen and same and abs(wrap_pi(t.yaw_rad - here.yaw_rad)) <= SAME_POSE_RAD:
            return t.box
    return here.box


def simulated_operator_boxes(
    recording, session: SpinSession, noise_px: float, seed: int = 0
) -> SpinAnnotations:
    """The two boxes a person would draw per spin: the true box plus human-like noise
    (from a still frame next to it where a passer-by hides the robot)."""
    rng = np.random.default_rng(seed)
    w, h = session.image_wh
    with Recording(recording) as rec:
        truths = rec.truths()
    spins = []
    for i, span in enumerate(session.spins):
        boxes = []
        for frame in (span.first_frame, span.last_frame):
            box = _drawable_box(truths, frame)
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


class SimOperator(Operator):
    """camera: the SimCamera the steps read (its truth log measures the run).

    turns: full turns per spin (the spin config's); draw_boxes False leaves the spin
    boxes to someone else; track_depth: see `taped_track`; start_yaw_offset_deg: how far
    off the first segment the robot is put down at the start of a run."""

    def __init__(
        self,
        sim: Simulation,
        camera,
        turns: int = 3,
        draw_boxes: bool = True,
        noise_px: float = 2.0,
        seed: int = 0,
        point: str = "centre",
        track_depth: float = 1.0,
        start_yaw_offset_deg: float = 20.0,
    ) -> None:
        self.sim, self.camera = sim, camera
        self.turns, self.draw_boxes, self.noise_px, self.seed = turns, draw_boxes, noise_px, seed
        self.point, self.track_depth = point, track_depth
        self.start_yaw_offset_rad = math.radians(start_yaw_offset_deg)
        self.turned_rad, self.last_yaw = 0.0, 0.0
        self.corners_m: list[tuple[float, float]] | None = None
        self.last_run: TrackRun | None = None

    # --- spin -------------------------------------------------------------------------

    def robot_placed(self, place: int, places: int) -> bool:
        """Carries the robot to the place, facing as if it had driven from the last one."""
        spots = spin_places(self.sim.room.drive_area, places)
        here, before = spots[place], spots[place - 1] if place else spots[-1]
        self.sim.place_robot(here[0], here[1], yaw_towards(before, here))
        self.turned_rad, self.last_yaw = 0.0, self.sim.state.yaw_rad
        return True

    def spin_finished(self, elapsed_s: float) -> bool:
        yaw = self.sim.state.yaw_rad
        if elapsed_s == 0.0:
            self.turned_rad = 0.0
        else:
            self.turned_rad += float(wrap_pi(yaw - self.last_yaw))
        self.last_yaw = yaw
        return self.turned_rad >= self.turns * 2 * math.pi - TURN_TOLERANCE_RAD

    def draw_spin_boxes(self, deploy: DeploymentPaths, events: EventSink = ignore) -> None:
        if not self.draw_boxes:
            super().draw_spin_boxes(deploy, events)
            return
        session = load_json(deploy.spin_recording / SPINS_FILE, SpinSession, "spin session")
        boxes = simulated_operator_boxes(deploy.spin_recording, session, self.noise_px, self.seed)
        write_json(boxes, deploy.spin_annotations)
        events(
            Message(
                "spin",
                f"simulated operator drew {2 * len(boxes.spins)} boxes: {deploy.spin_annotations}",
            )
        )

    def draw_more_spin_boxes(
        self, deploy: DeploymentPaths, requests: list[tuple[int, int]], events: EventSink = ignore
    ) -> int:
        if not self.draw_boxes:
            return super().draw_more_spin_boxes(deploy, requests, events)
        annotations = load_json(deploy.spin_annotations, SpinAnnotations, "annotations")
        with Recording(deploy.spin_recording) as rec:
            truths = rec.truths()
        rng = np.random.default_rng([self.seed, len(requests)])
        spins, drawn = list(annotations.spins), 0
        w, h = annotations.image_wh
        for k, asked in requests:
            frame = _nearest_whole(truths, spins[k], asked)
            if frame is None:
                continue  # hidden all around there: a person cannot draw it either
            box = truths[frame].box
            noisy = np.clip(
                np.array(box.xyxy_px) + rng.normal(0.0, self.noise_px, 4), 0, [w, h, w, h]
            )
            more = [*spins[k].more_boxes, DrawnBox(frame=frame, box_xyxy_px=tuple(noisy))]
            spins[k] = spins[k].model_copy(update={"more_boxes": more})
            drawn += 1
        if drawn:
            write_json(annotations.model_copy(update={"spins": spins}), deploy.spin_annotations)
        events(Message("label_spins", f"simulated operator drew {drawn} more spin boxes"))
        return drawn

    # --- wander and follow ------------------------------------------------------------

    def draw_geofence(self, deploy: DeploymentPaths) -> None:
        write_json(drive_area_geofence(self.sim.room, self.sim.camera), deploy.geofence)

    def draw_path(self, deploy: DeploymentPaths) -> None:
        """Tapes a U over the drive area and reads the detected box at its corners."""
        from camservo.detect.steps import load_deployment_detector

        corners_m = taped_track(self.sim.room.drive_area, depth=self.track_depth)
        detector = load_deployment_detector(deploy)
        path = path_from_taped_corners(self.sim, self.camera, detector, corners_m, self.point)
        write_json(path, deploy.path_file)
        (deploy.follow_dir / TAPED_CORNERS_FILE).write_text(
            json.dumps({"corners_m": corners_m}, indent=1) + "\n"
        )

    def start_follow(self, deploy: DeploymentPaths) -> None:
        """The robot put down on the first taped corner, a little off the first segment."""
        taped = deploy.follow_dir / TAPED_CORNERS_FILE
        self.corners_m = None
        if taped.is_file():
            self.corners_m = [tuple(c) for c in json.loads(taped.read_text())["corners_m"]]
            (x0, y0), first_b = self.corners_m[0], self.corners_m[1]
            yaw = yaw_towards(self.corners_m[0], first_b) + self.start_yaw_offset_rad
            self.sim.place_robot(x0, y0, yaw)
        self.camera.truth_log_for_evaluation = []

    def measure_follow(self) -> dict[str, float]:
        """Cross-track error on the floor against the taped track, when it is known."""
        truths = self.camera.truth_log_for_evaluation or []
        self.camera.truth_log_for_evaluation = None
        if self.corners_m is None or not truths:
            self.last_run = None
            return {}
        self.last_run = run = measure_on_track(truths, self.corners_m)
        return {
            "max_xte_m": run.max_xte_m,
            "mean_xte_m": run.mean_xte_m,
            "end_error_m": run.end_error_m,
        }


def _nearest_whole(truths: list, spin, asked: int) -> int | None:
    """The frame nearest the one asked for, within an eighth of the spin, where the robot
    stands whole enough to draw and no box is drawn yet: a person told to draw on a
    frame where someone hides the robot draws it a few frames on."""
    drawn = {f for f, _ in spin.drawn()}
    reach = max(1, (spin.last_frame - spin.first_frame) // 8)
    for f in sorted(range(asked - reach, asked + reach + 1), key=lambda f: abs(f - asked)):
        inside = spin.first_frame < f < spin.last_frame and f not in drawn
        t = truths[f] if inside else None
        if t is not None and t.box is not None and t.visible_fraction >= WHOLE_ENOUGH:
            return f
    return None
