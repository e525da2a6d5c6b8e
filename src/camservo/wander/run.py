"""The wander loop: camera -> detector -> wander controller -> robot, all of it recorded.

Works on any FrameSource and RobotLink; the robot is stopped on every way out (end,
fault, Ctrl-C). `also_record` lets the simulator add its ground truth of each frame to the
recording, for evaluation only; this loop never looks at it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rich.progress import Progress

from camservo.detect.detector import Detector, RobotTracker
from camservo.interrupt import stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.io.recording import Recorder
from camservo.wander.controller import WanderController


@dataclass(frozen=True)
class WanderSummary:
    frames: int
    seconds: float
    detected_share: float
    turns: int
    blind_stops: int
    stall_stops: int  # stops because the box stood still while the robot drove
    interrupted: bool


def run_wander(
    camera: FrameSource,
    robot: RobotLink,
    detector: Detector,
    controller: WanderController,
    out: Path,
    duration_s: float,
    also_record: Callable[[Recorder], None] | None = None,
) -> WanderSummary:
    tracker = RobotTracker()
    frames = detected = turns = 0
    t_first: float | None = None
    t_s = 0.0
    with stop_on_signals() as stop, Recorder(out) as rec, robot, camera, Progress() as progress:
        task = progress.add_task("Wandering", total=duration_s)
        for frame in camera:
            t_s = frame.t_s
            t_first = t_s if t_first is None else t_first
            chosen = tracker.choose(detector.detect(frame))
            was_turning = controller.mode == "turn"
            sent = robot.send(controller.step(t_s, chosen.box if chosen else None))
            turns += int(controller.mode == "turn" and not was_turning)
            rec.write_frame(frame)
            rec.write_detection(
                t_s, chosen.box if chosen else None, chosen.score if chosen else 0.0
            )
            rec.write_command(t_s, sent)
            if also_record is not None:
                also_record(rec)
            frames += 1
            detected += int(chosen is not None)
            progress.update(task, completed=t_s - t_first)
            if stop.requested or t_s - t_first >= duration_s:
                break
        rec.write_command(t_s, robot.stop())
    return WanderSummary(
        frames=frames,
        seconds=t_s - (t_first or 0.0),
        detected_share=detected / max(frames, 1),
        turns=turns,
        blind_stops=controller.blind_stops,
        stall_stops=controller.stall_stops,
        interrupted=stop.requested,
    )
