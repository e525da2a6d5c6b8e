"""`camservo demo`: a whole deployment in the simulator, end to end, with no human.

Spins with the simulated operator's boxes, box interpolation and the turn model, the
detector, geofenced wandering, heading labels, the orientation network, one run along a
taped track, and a report. Every step is the library function its own CLI command calls,
on the files the step before wrote, so any of them can be rerun alone.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from camservo.deployment import Deployment, DeploymentConfig, open_deployment
from camservo.errors import CamservoError

if TYPE_CHECKING:
    from camservo.sim.trials import TrialRun

Profile = Literal["default", "small"]

# default: 640x480 as in the benchmarks, sized to finish in about 20 minutes on 2 cores.
# small: 320x240 and a 3-minute wander, about 10 minutes: a smoke test of every step, run
# by the end-to-end test. Its detector works (mAP50 0.995) but its heading network does
# not (median 22 degrees at 48 px from 3 minutes; 64 px from 5 minutes was no better),
# so its path-following run stops for low heading confidence.
# (Smaller still does not work: a YOLO trained on 160x120 spins in a minute finds nothing.)
PROFILES: dict[str, dict] = {
    "default": {
        "sim": {"camera": {"width_px": 640, "height_px": 480, "fps": 10}},
        "wander_minutes": 6.0,
        "wander_fps": 5,
        "orient": {"epochs": 6, "min_steps": 450, "test_minutes": 1.0},
    },
    "small": {
        "sim": {"camera": {"width_px": 320, "height_px": 240, "fps": 10}},
        "detector": {"window_px": 128},
        "wander_minutes": 3.0,
        "wander_fps": 10,
        "orient_labels": {"min_move_px": 4.0},
        "orient": {
            "epochs": 6,
            "min_steps": 300,
            "test_minutes": 0.5,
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
    over = {k: prof[k] for k in ("sim", "spin", "detector", "orient_labels") if k in prof}
    over["sim"] = _merge(over.get("sim", {}), {"room": room, "robot": robot, "seed": seed})
    over["orient"] = prof["orient"]
    return DeploymentConfig.model_validate(_merge(base, over))


def _with_fps(deploy: Deployment, fps: float) -> None:
    cfg = deploy.load_config()
    camera = cfg.sim.camera.model_copy(update={"fps": fps})
    deploy.save_config(
        cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"camera": camera})})
    )


def run_demo(
    root: Path,
    room: str = "office_1",
    robot: str = "turtlebot2",
    profile: Profile = "default",
    seed: int = 0,
    on_step: Callable[[str, float], None] | None = None,
) -> DemoReport:
    """Every deployment step in order in a new folder; returns the times and figures."""
    from camservo.detect.steps import train_detector
    from camservo.orient.steps import label_orientation, train_orientation_step
    from camservo.sim.follow_sim import follow_in_sim
    from camservo.sim.spin_operator import spin_in_sim
    from camservo.sim.wander_sim import wander_in_sim
    from camservo.spin.steps import label_spins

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
        if on_step is not None:
            on_step(name, report.step_s[name])
        return out

    spins = step("spin", lambda: spin_in_sim(deploy))
    labels = step("label spins", lambda: label_spins(deploy, cfg.spin.interpolation))
    detector = step("train detector", lambda: train_detector(deploy, cfg.detector))
    wander_fps = prof["wander_fps"]
    _with_fps(deploy, wander_fps)
    wander = step("wander", lambda: wander_in_sim(deploy, prof["wander_minutes"]))
    _with_fps(deploy, cfg.sim.camera.fps)
    heading = step("label orientation", lambda: label_orientation(deploy, cfg.orient_labels))
    orient = step("train orientation", lambda: train_orientation_step(deploy, cfg.orient))
    follow = step("follow", lambda: follow_in_sim(deploy, seed=seed))
    report.figures = {
        "room": room,
        "robot": robot,
        "profile": profile,
        "spins": len(spins.spins),
        "turn_model_s_per_rad": labels.rotation.s_per_rad,
        "detector_map50": detector.map50,
        "wander_minutes": wander.seconds / 60.0,
        "wander_detected_share": wander.detected_share,
        "labelled_frames": int(heading.labelled.size),
        "orientation_test_median_deg": orient["test_vs_labels"].get("median_deg"),
        "follow_completed": follow.summary.completed,
        "follow_fault": follow.summary.fault,
        "follow_max_xte_m": follow.max_xte_m,
        "follow_mean_xte_m": follow.mean_xte_m,
        "follow_end_error_m": follow.end_error_m,
    }
    write_report(report, follow, deploy)
    return report


def write_report(report: DemoReport, run: TrialRun, deploy: Deployment) -> Path:
    """report.md, summary.json and the run's plot in the demo folder."""
    from camservo.sim.follow_sim import TAPED_CORNERS_FILE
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
