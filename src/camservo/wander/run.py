"""The wander loop: camera -> detector -> wander controller -> robot, all of it recorded.

Works on any FrameSource and RobotLink; the robot is stopped on every way out (end,
fault, Ctrl-C, SIGTERM, a stop request). The camera adds what it knows beyond the picture
to the recording (the simulator: its ground truth, for evaluation only); this loop never
looks at it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from camservo.detect.detector import Detector, RobotTracker
from camservo.events import EventSink, Loop, Message, Progress, ignore
from camservo.geometry import check_drawing
from camservo.interrupt import StopRequest, stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.io.recording import Recorder
from camservo.orient.live import HeadingLearner
from camservo.stall import FrozenPictureWatch
from camservo.types import STOP, Frame, Twist
from camservo.wander.controller import WanderController

STEP = "wander"
PROGRESS_EVERY_S = 1.0


@dataclass(frozen=True)
class WanderSummary:
    frames: int
    seconds: float
    detected_share: float
    turns: int
    blind_stops: int
    stall_stops: int  # stops because the box stood still while the robot drove
    interrupted: bool
    heading_learned: bool = False  # ended early: the heading network stopped improving
    heading_val_median_deg: float | None = None  # the background trainer's best
    frozen_stops: int = 0  # stops because the camera's picture stopped changing


def run_wander(
    camera: FrameSource,
    robot: RobotLink,
    detector: Detector,
    controller: WanderController,
    out: Path,
    duration_s: float,
    events: EventSink = ignore,
    stop_request: StopRequest | None = None,
    learner: HeadingLearner | None = None,
) -> WanderSummary:
    """Wander until duration_s, a stop request, or (with a learner) until the heading
    network it trains in the background stops improving."""
    tracker = RobotTracker()
    learned = False
    frames = detected = turns = 0
    t_first: float | None = None
    t_s, last_progress_s = 0.0, -PROGRESS_EVERY_S
    blind_s = controller.cfg.blind_timeout_s
    picture = FrozenPictureWatch(blind_s) if camera.repeats_pictures else None
    sent, frozen_stops = STOP, 0
    fence_px = list(controller.fence.polygon_px)
    with (
        stop_on_signals() as signals,
        Recorder(out, clock_s=camera.now_s, geofence_px=fence_px) as rec,
    ):
        rec.listen(robot)  # the link's own repeats and zeros too
        requests = [r for r in (signals, stop_request) if r is not None]
        try:
            for frame in camera:
                if t_first is None:
                    fence_wh = controller.fence.image_wh
                    check_drawing("the geofence", "in use", fence_wh, [], frame.size_wh)
                t_s = frame.t_s
                t_first = t_s if t_first is None else t_first
                chosen = tracker.choose(detector.detect(frame), t_s)
                box = chosen.box if chosen else None
                was_turning = controller.mode == "turn"
                moving = not sent.is_zero
                frozen = picture is not None and picture.update(t_s, frame.image_bgr, moving)
                if frozen or not robot.reachable:  # a robot cut off is told nothing
                    frozen_stops += int(moving and frozen)
                    sent = robot.send(STOP)
                else:
                    sent = robot.send(controller.step(t_s, box))
                turns += int(controller.mode == "turn" and not was_turning)
                rec.write_frame(frame)
                camera.write_extras(rec)
                rec.write_detection(t_s, box, chosen.score if chosen else 0.0)
                rec.write_command(t_s, sent)
                frames += 1
                detected += int(chosen is not None)
                events(_loop_event(frame, chosen, sent, controller.mode, camera.now_s()))
                if t_s - last_progress_s >= PROGRESS_EVERY_S:
                    events(Progress(STEP, "seconds wandered", t_s - t_first, duration_s))
                    last_progress_s = t_s
                if learner is not None:
                    learner.add(frame, box, sent)
                    _report_learning(learner, events)
                    learned = learner.done(t_s - t_first)
                if learned or any(r.requested for r in requests) or t_s - t_first >= duration_s:
                    break
        finally:
            rec.write_command(t_s, robot.stop())
    return WanderSummary(
        frames=frames,
        seconds=t_s - (t_first or 0.0),
        detected_share=detected / max(frames, 1),
        turns=turns,
        blind_stops=controller.blind_stops,
        stall_stops=controller.stall_stops,
        interrupted=any(r.requested for r in requests),
        heading_learned=learned,
        heading_val_median_deg=learner.latest.best_median_deg
        if learner is not None and learner.latest is not None
        else None,
        frozen_stops=frozen_stops,
    )


def _report_learning(learner: HeadingLearner, events: EventSink) -> None:
    for status in learner.poll():
        events(
            Progress(
                STEP,
                f"heading network's training rounds (validation median "
                f"{status.val_median_deg:.2f} deg on {status.val_frames} frames, best "
                f"{status.best_median_deg:.2f}, {status.labelled} labelled)",
                status.round,
            )
        )
    if learner.error is not None:
        events(Message(STEP, learner.error, "warn"))
        learner.error = None


def _loop_event(frame: Frame, chosen, sent: Twist, mode: str, now_s: float) -> Loop:
    box = chosen.box if chosen is not None else None
    return Loop(
        step=STEP,
        t_s=now_s,
        frame_t_s=frame.t_s,
        box_xyxy_px=tuple(float(x) for x in box.xyxy_px) if box is not None else None,
        point_px=tuple(float(x) for x in box.centre_px) if box is not None else None,
        detection_score=float(chosen.score) if chosen is not None else None,
        phi_rad=None,
        heading_confidence=None,
        v_mps=sent.v_mps,
        omega_radps=sent.omega_radps,
        mode=mode,
        phase=f"wandering: {mode}",
    )
