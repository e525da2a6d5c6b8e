"""`camservo demo`: a whole deployment in the simulator, end to end, with no human.

Spins with the simulated operator's boxes, box interpolation and the turn model, the
detector, geofenced wandering, heading labels, the orientation network, one run along a
taped track, and a report. Every step is the library function its own CLI command calls,
on the files the step before wrote, so any of them can be rerun alone.
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from camservo.control.step import FollowOptions
from camservo.deploy.devices import open_devices
from camservo.deployment import Deployment, DeploymentConfig, open_deployment
from camservo.detect.config import SMOKE_DETECTOR
from camservo.detect.steps import train_detector
from camservo.errors import CamservoError
from camservo.events import EventSink, Result, ignore
from camservo.orient.steps import label_orientation, train_orientation_step
from camservo.sim.operator import TAPED_CORNERS_FILE
from camservo.sim.scoring import score_vs_truth
from camservo.sim.trials import TrialRun, run_trial
from camservo.spin.procedure import spin
from camservo.spin.steps import label_spins
from camservo.wander.step import wander

Profile = Literal["default", "small", "tiny"]

# default: 640x480 as in the benchmarks, an 8-minute wander, and the heading network with
# 12 of Lite0's 16 blocks frozen for 30 epochs (alone on the cores: 546 s of steps, a
# test median of 2.75 degrees against the labels and 3.11 against the truth, the path
# to the end with 6.7 cm at most). With a 6-minute wander the runs spread from 3.2 to
# 6.9 degrees against the labels, as the test minute's headings had few labels or many.
# The whole network for 6 epochs erred 5.5 degrees on the same renders, yet was unsure
# on the track's second leg, driving away from the camera, and the run ran out of time
# there (docs/results/demo.md).
# small: the end-to-end test's, every step in about 7 minutes: 120 detector steps
# (mAP50 0.995) and the heading network with 12 of Lite0's 16 blocks frozen for 30
# epochs (one run: 424 s in all, a test median of 3.4 degrees against the labels and 2.9
# against the truth, the path to the end with 7.9 cm at most). With 14 frozen blocks
# (391 s) it erred 4.5 degrees, unsure and wrong (47 degrees) on the views from behind
# of the track's second leg, and the run gave up there; 2 epochs of fine-tuning the
# whole network after it did not improve its validation error. It keeps the default's
# 6-minute wander: on a 4-minute one (775 to 812 labelled frames) a run gave up for low
# heading confidence by its first corner.
# tiny: a smoke run of every step at 320x240 in a few minutes; its heading network does
# not learn at that size (a median of 16 to 22 degrees at 48 px crops), so its run stops
# for low heading confidence.
PROFILES: dict[str, dict] = {
    "default": {
        "sim": {"camera": {"width_px": 640, "height_px": 480, "fps": 10}},
        "wander": {"minutes": 8.0},
        "wander_fps": 5,
        "orient": {"epochs": 30, "min_steps": 450, "test_minutes": 1.0, "frozen_blocks": 12},
    },
    "small": {
        "sim": {"camera": {"width_px": 640, "height_px": 480, "fps": 10}},
        "detector": {"steps": 120},
        "wander": {"minutes": 6.0},
        "wander_fps": 5,
        "orient": {"epochs": 30, "min_steps": 450, "test_minutes": 1.0, "frozen_blocks": 12},
    },
    "tiny": {
        "sim": {"camera": {"width_px": 320, "height_px": 240, "fps": 10}},
        "spin": {"places": 3, "turns": 1},
        "detector": SMOKE_DETECTOR,
        "wander": {"minutes": 0.5, "learn_heading": False},
        "wander_fps": 5,
        "orient_labels": {"min_move_px": 4.0},
        "orient": {
            "test_minutes": 0.1,
            "epochs": 1,
            "min_steps": 0,
            "batch": 16,
            "net": {"crop_px": 48},
        },
    },
}


@dataclass
class DemoReport:
    root: Path
    step_s: dict[str, float] = field(default_factory=dict)
    figures: dict[str, object] = field(default_factory=dict)

    @property
    def total_s(self) -> float:
        return sum(self.step_s.values())


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base.get(k, {}), v) if isinstance(v, dict) else v
    return out


def demo_config(room: str, robot: str, profile: Profile, seed: int) -> DeploymentConfig:
    prof = PROFILES[profile]
    base = DeploymentConfig().model_dump()
    over = {k: prof[k] for k in ("sim", "spin", "detector", "wander", "orient_labels") if k in prof}
    over["sim"] = _merge(over.get("sim", {}), {"room": room, "robot": robot, "seed": seed})
    over["orient"] = prof["orient"]
    return DeploymentConfig.model_validate(_merge(base, over))


def _with_fps(cfg: DeploymentConfig, fps: float) -> DeploymentConfig:
    camera = cfg.sim.camera.model_copy(update={"fps": fps})
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"camera": camera})})


def run_demo(
    root: Path,
    room: str = "office_1",
    robot: str = "turtlebot2",
    profile: Profile = "default",
    seed: int = 0,
    events: EventSink = ignore,
) -> DemoReport:
    """Every deployment step in order in a new folder; returns the times and figures.

    Each step is the one its CLI command and the page run, on the in-process simulator
    with the simulated operator; a Result event closes each step with its time."""
    if profile not in PROFILES:
        raise CamservoError(f"demo profile {profile!r} is not one of {sorted(PROFILES)}")
    root = Path(root)
    if root.exists() and any(root.iterdir()):
        raise CamservoError(f"demo folder {str(root)!r} is not empty; give a new one")
    deploy = open_deployment(root, create=True)
    cfg = demo_config(room, robot, profile, seed)
    deploy.save_config(cfg)
    prof = PROFILES[profile]
    report = DemoReport(root)

    def step(name: str, fn: Callable[[], object]) -> object:
        t0 = time.monotonic()
        out = fn()
        report.step_s[name] = time.monotonic() - t0
        events(Result("demo", {"step": name, "seconds": report.step_s[name]}, ""))
        return out

    spins = step("spin", lambda: _moving(spin, deploy, cfg, cfg.spin, events))
    labels = step("label spins", lambda: _labelling(deploy, cfg, events))
    detector = step("train detector", lambda: train_detector(deploy, cfg.detector, events))
    wander_cfg = _with_fps(cfg, prof["wander_fps"])
    learning = functools.partial(wander, heading=cfg.heading_training())
    wandered = step("wander", lambda: _moving(learning, deploy, wander_cfg, cfg.wander, events))
    heading = step("label orientation", lambda: label_orientation(deploy, cfg.orient_labels))
    orient = step(
        "train orientation", lambda: train_orientation_step(deploy, cfg.orient, events=events)
    )
    options = FollowOptions(follow=cfg.follow, safety=cfg.safety, max_seconds=300.0)
    run = step("follow", lambda: _follow_run(deploy, cfg, options, events))
    report.figures = {
        "room": room,
        "robot": robot,
        "profile": profile,
        "spins": len(spins.session.spins),
        "turn_model_s_per_rad": labels.rotation.s_per_rad,
        "detector_map50": detector.map50,
        "wander_minutes": wandered.seconds / 60.0,
        "wander_detected_share": wandered.detected_share,
        "wander_heading_learned": wandered.heading_learned,
        "labelled_frames": int(heading.labelled.size),
        "heading_median_deg_labels": orient["test_vs_labels"].get("median_deg"),
        "heading_median_deg_true": score_vs_truth(deploy, orient, cfg.orient, heading).get(
            "median_deg"
        ),
        "follow_completed": run.summary.completed,
        "follow_fault": run.summary.fault,
        "follow_max_xte_m": run.max_xte_m,
        "follow_mean_xte_m": run.mean_xte_m,
        "follow_end_error_m": run.end_error_m,
    }
    write_report(report, run, deploy)
    return report


def _moving(step_fn, deploy: Deployment, cfg: DeploymentConfig, options, events: EventSink):
    """A step that moves the robot, on the simulator's devices opened for it alone."""
    with open_devices(cfg, events) as devices:
        return step_fn(deploy, devices, options, events)


def _labelling(deploy: Deployment, cfg: DeploymentConfig, events: EventSink):
    """The label step, with the simulated operator to draw a box where it asks for one."""
    with open_devices(cfg, events) as devices:
        return label_spins(deploy, cfg.spin.interpolation, events, devices.operator)


def _follow_run(
    deploy: Deployment, cfg: DeploymentConfig, options: FollowOptions, events: EventSink
) -> TrialRun:
    """The follow step as one of the trials: put down 20 degrees off the first segment."""
    return run_trial(deploy, cfg.sim, options, math.radians(20.0), events=events)


def write_report(report: DemoReport, run: TrialRun, deploy: Deployment) -> Path:
    """report.md, summary.json and the run's plot in the demo folder."""
    from camservo.sim.plots import plot_runs

    corners = json.loads((deploy.follow_dir / TAPED_CORNERS_FILE).read_text())["corners_m"]
    png = None
    if run.t_s.size:
        title = f"{report.figures['room']}: the demo's run"
        png = plot_runs(
            corners, {title: [(run.t_s, run.xy_m, run.xte_m)]}, report.root / "follow.png"
        )
    summary = {"step_s": report.step_s, "total_s": report.total_s, **report.figures}
    (report.root / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    f = report.figures
    lines = [
        f"# camservo demo: {f['room']}, {f['robot']}, profile {f['profile']}",
        "",
        "| step | seconds |",
        "|---|---:|",
        *(f"| {name} | {s:.0f} |" for name, s in report.step_s.items()),
        f"| **total** | **{report.total_s:.0f}** |",
        "",
        "| figure | value |",
        "|---|---|",
        *(f"| {k} | {_fmt(v)} |" for k, v in f.items()),
        "",
    ]
    if png is not None:
        lines += ["![the run along the taped track](follow.png)", ""]
    out = report.root / "report.md"
    out.write_text("\n".join(lines))
    return out


def _fmt(v: object) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)
