"""The follow loop: camera -> perception -> safety -> follower -> limits -> robot.

Works on any FrameSource and RobotLink, the simulator's or a real camera's and robot's.
Every way out (the last corner, a fault, a stop request, Ctrl-C, SIGTERM, an exception)
leaves the robot stopped: zero is sent at once on each safety stop and again on the way
out. The camera and the link stay open: whoever opened them closes them.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from camservo.control.config import SafetyConfig
from camservo.control.flip_gate import FlipGate
from camservo.control.follower import PathFollower
from camservo.control.heading_filter import HeadingFilter
from camservo.control.safety import CommandLimiter, SafetyMonitor, standstill
from camservo.errors import CamservoError
from camservo.geometry import check_drawing
from camservo.interrupt import StopRequest, stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.io.recording import Recorder
from camservo.perception.pose import Perception
from camservo.stall import FrozenPictureWatch
from camservo.types import STOP, RobotPose, Twist


@dataclass
class FollowSummary:
    completed: bool = False
    frames: int = 0
    seconds: float = 0.0
    fault: str | None = None
    interrupted: bool = False
    stops: dict[str, int] = field(default_factory=dict)
    measured: dict[str, float] = field(default_factory=dict)  # by the operator, if anything


@dataclass(frozen=True)
class LoopStep:
    """What one pass of the loop saw and did, for recorders, GUIs and tests."""

    t_s: float
    pose: RobotPose | None
    command: Twist
    reason: str | None
    mode: str
    frame_t_s: float | None = None  # capture time of the newest frame


def run_follow(
    camera: FrameSource,
    robot: RobotLink,
    perception: Perception,
    follower: PathFollower,
    safety_cfg: SafetyConfig,
    out: Path | None = None,
    max_duration_s: float = 600.0,
    on_step: Callable[[LoopStep], None] | None = None,
    stop_request: StopRequest | None = None,
) -> FollowSummary:
    """Follow the path until the last corner; stop the robot on every way out."""
    cfg = follower.cfg
    safety = SafetyMonitor(safety_cfg, follower.path)
    limiter = CommandLimiter(safety_cfg, cfg.v_mps, max(cfg.max_omega_radps, cfg.turn_omega_radps))
    heading = HeadingFilter(cfg.heading_filter)
    gate = FlipGate(cfg.flip_gate, safety_cfg.min_heading_confidence)
    summary = FollowSummary()
    recorder = None
    if out is not None:
        corners_px = list(follower.path.corners_px)
        recorder = Recorder(out, clock_s=camera.now_s, path_px=corners_px)
        recorder.listen(robot)  # the link's own repeats and zeros too
    t0 = last_frame_t = faulted_since = clean_since = None
    sent = STOP
    picture = FrozenPictureWatch(safety_cfg.frame_timeout_s) if camera.repeats_pictures else None
    fault_s, last_now = 0.0, None  # time in faults since the last real recovery
    try:
        with stop_on_signals() as signals:
            requests = [r for r in (signals, stop_request) if r is not None]

            def stop_requested() -> bool:
                return any(r.requested for r in requests)

            while not stop_requested():
                frame = camera.read_within(safety_cfg.frame_timeout_s)
                now = camera.now_s()
                t0 = now if t0 is None else t0
                pose = None
                if frame is not None and frame.t_s != last_frame_t:
                    if last_frame_t is None:
                        path_wh = follower.path.image_wh
                        check_drawing("the path", "in use", path_wh, [], frame.size_wh)
                    last_frame_t = frame.t_s
                    if picture is not None:
                        picture.update(now, frame.image_bgr, not sent.is_zero)
                    pose = heading.observe(perception.observe(frame), frame.t_s)
                    pose = gate.observe(pose, frame.t_s)
                frozen = picture is not None and picture.frozen
                linked = robot.reachable
                reason = safety.check(now, last_frame_t, pose, sent.v_mps, frozen, linked)
                if reason is not None:
                    faulted_since = now if faulted_since is None else faulted_since
                    fault_s += 0.0 if last_now is None else now - last_now
                    clean_since = None
                    command = limiter.limit(
                        now, standstill(reason, now - faulted_since, safety_cfg)
                    )
                elif safety.usable(pose):
                    command = limiter.limit(now, follower.step(pose))
                    faulted_since = None
                    clean_since = now if clean_since is None else clean_since
                    if now - clean_since >= safety_cfg.recovered_after_s:
                        fault_s = 0.0
                else:
                    command = limiter.last  # a short miss or doubt: the last command stands
                try:
                    sent = robot.send(command)
                except (CamservoError, OSError) as err:
                    summary.fault = f"robot link failed: {err}"
                    break
                heading.commanded(sent)
                gate.commanded(sent)
                summary.frames += frame is not None
                if recorder is not None and frame is not None:
                    recorder.write_frame(frame)
                    camera.write_extras(recorder)
                    recorder.write_detection(
                        frame.t_s,
                        pose.box if pose else None,
                        pose.detection_score if pose else 0,
                        pose=pose,
                    )
                    recorder.write_command(frame.t_s, sent)
                if on_step is not None:
                    on_step(
                        LoopStep(
                            now,
                            pose,
                            sent,
                            reason,
                            follower.mode,
                            last_frame_t,
                        )
                    )
                summary.seconds = now - t0
                if follower.done:
                    summary.completed = True
                    break
                if safety.latched is not None:
                    summary.fault = safety.latched
                    break
                last_now = now
                if reason is not None and fault_s > safety_cfg.give_up_s:
                    summary.fault = (
                        f"gave up after {safety_cfg.give_up_s:g} s stopped without recovering: "
                        f"{reason}"
                    )
                    break
                if summary.seconds > max_duration_s:
                    summary.fault = f"did not reach the last corner in {max_duration_s:g} s"
                    break
            summary.interrupted = stop_requested()
            _stop_quietly(robot, recorder, camera)
    finally:
        with contextlib.suppress(CamservoError, OSError):
            robot.stop()  # on an exception too; the devices' owner closes them
        if recorder is not None:
            recorder.close()
    summary.stops = dict(safety.stops)
    return summary


def _stop_quietly(robot: RobotLink, recorder: Recorder | None, camera: FrameSource) -> None:
    """Zero now, before the context managers close the link (which sends zero again)."""
    try:
        sent = robot.stop()
    except (CamservoError, OSError):
        return
    if recorder is not None:
        recorder.write_command(camera.now_s(), sent)
