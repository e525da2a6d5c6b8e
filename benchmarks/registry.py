"""Every benchmark: what it measures, what it reads, what it writes, and the order.

A benchmark reads the work folders of the benchmarks it depends on (the detector
benchmark's deployments before orientation's, orientation's before the trials and the
analyses of its wanders) and writes its results files. This module imports no benchmark
script: `list` stays fast; a script is imported only to run it or to ask whether its work
is there (`outputs(work, profile)`, for the scripts others depend on).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.common import suffix_of


@dataclass(frozen=True)
class Context:
    """One harness run: the profile, the work root (runs/ by default) and the results folder."""

    profile: str
    work: Path
    results: Path

    @property
    def orient_work(self) -> Path:
        return self.work / "bench_orient" / self.profile


@dataclass(frozen=True)
class Benchmark:
    name: str
    description: str
    results: tuple[str, ...]  # file names for the full profile; others add _quick / _tiny
    keys: tuple[str, ...]  # the top-level keys of the first results file
    args: Callable[[Context], list[str]]  # beyond --profile and --results
    deps: tuple[str, ...] = ()
    work: str | None = None  # its own folder under the work root, for those after it
    outputs_in: str | None = None  # the module whose outputs(work, profile) lists them
    reads: str = "nothing"

    @property
    def module(self) -> str:
        return f"benchmarks.{self.name}"

    def results_paths(self, results: Path, profile: str) -> list[Path]:
        suffix = suffix_of(profile)
        return [results / f"{Path(f).stem}{suffix}{Path(f).suffix}" for f in self.results]

    def argv(self, ctx: Context) -> list[str]:
        return ["--profile", ctx.profile, "--results", str(ctx.results), *self.args(ctx)]

    def missing_work(self, ctx: Context) -> list[Path]:
        """Files of its work folder that the benchmarks after it read and that are missing."""
        if self.work is None:
            return []
        outputs = importlib.import_module(self.outputs_in or self.module).outputs
        return [p for p in outputs(ctx.work / self.work, ctx.profile) if not p.exists()]

    def main(self) -> Callable[[list[str] | None], int]:
        return importlib.import_module(self.module).main


def _orient(ctx: Context) -> list[str]:
    return ["--orient-work", str(ctx.orient_work)]


BENCHMARKS: dict[str, Benchmark] = {
    b.name: b
    for b in [
        Benchmark(
            "architecture",
            "issue 22's figures measured from the tree: README lines, step functions, "
            "upward imports, test lane times",
            ("architecture.json",),
            ("readme_lines", "step_functions", "upward_imports", "test_fast_s", "test_all_s"),
            lambda ctx: [],
            reads="the source tree",
        ),
        Benchmark(
            "sim_render",
            "rendering plus stepping cost per simulated frame, every room, two resolutions",
            ("sim_render.json",),
            ("machine", "rooms"),
            lambda ctx: [],
        ),
        Benchmark(
            "orient_step_cost",
            "seconds per training step of the orientation network at 64, 96 and 128 px",
            ("orient_step_cost.json",),
            ("command", "threads", "s_per_step_batch32", "ratio_128_to_96"),
            lambda ctx: [],
        ),
        Benchmark(
            "detector",
            "the detector step per room and robot: spins, box interpolation, YOLO, "
            "mAP50 and recall on another recording",
            ("detector.json",),
            ("rooms",),
            lambda ctx: ["--work", str(ctx.work / "bench_detector")],
            work="bench_detector",
            reads="the simulator",
        ),
        Benchmark(
            "orientation",
            "the paper's Table I: orientation models on full and scarce data per room",
            ("orientation.json", "orientation_table.md", "orientation_table.csv"),
            ("profile", "default_model", "bars", "rooms", "wander", "wall_s_this_run"),
            lambda ctx: [
                "--work",
                str(ctx.work / "bench_orient"),
                "--detector-work",
                str(ctx.work / "bench_detector"),
            ],
            deps=("detector",),
            work="bench_orient",
            outputs_in="benchmarks.orientation_profiles",  # no torch: the plan stays quick
            reads="detector's deployments (bench_detector/ROOM_turtlebot2)",
        ),
        Benchmark(
            "trials",
            "the paper's autonomy trials (Fig. 6): runs along taped tracks, plain and compensated",
            ("trials.json",),
            ("rooms", "demo_wall_s", "command"),
            lambda ctx: ["--work", str(ctx.work / "bench_trials"), *_orient(ctx)],
            deps=("orientation",),
            reads="orientation's deployments (detector, full_AvgPool1FC model)",
        ),
        Benchmark(
            "heading_trust",
            "issue 26's passers-by: trials with a person stepping in front of the robot, "
            "flips acted on",
            (
                "heading_trust.json",
                "heading_trust_passers_by.png",
                "heading_trust_trials.png",
                "heading_trust_reliability.png",
            ),
            ("rooms", "passers_by", "trials", "command"),
            lambda ctx: ["--work", str(ctx.work / "bench_heading_trust"), *_orient(ctx)],
            deps=("orientation",),
            reads="orientation's office_1 deployment, or --deployment (a camservo demo folder)",
        ),
        Benchmark(
            "latency",
            "frame-to-command latency through MJPEG over HTTP in and Zenoh cmd_vel out",
            ("latency.json",),
            ("loop_hz", "p50_ms", "p99_ms", "seconds"),
            lambda ctx: ["--work", str(ctx.work / "bench_latency"), *_orient(ctx)],
            deps=("orientation",),
            reads="orientation's office_1 deployment (wander recording, models)",
        ),
        Benchmark(
            "latency_learner",
            "the same loop while the heading network trains in the background (wandering)",
            ("latency_learner.json",),
            ("loop_hz", "p50_ms", "p99_ms", "learner_rounds"),
            lambda ctx: ["--work", str(ctx.work / "bench_latency_learner"), *_orient(ctx)],
            deps=("orientation",),
            reads="orientation's office_1 deployment (wander recording, models)",
        ),
        Benchmark(
            "gui_viewer",
            "the control loop's rate without and with a browser on the live view",
            ("gui.json",),
            ("loop_hz_without_viewer", "loop_hz_with_viewer", "view_fps"),
            _orient,
            deps=("orientation",),
            reads="orientation's office_1 deployment; Debian's chromium",
        ),
        Benchmark(
            "detector_window",
            "the windowed detector against the whole-frame one on a recorded wander",
            ("detector_window.json",),
            ("command", "frames", "whole_frame", "windowed", "window_fallbacks"),
            _orient,
            deps=("orientation",),
            reads="orientation's wander recordings",
        ),
        Benchmark(
            "detector_scores",
            "detector scores of the robot and of false boxes on the recorded wanders",
            ("detector_scores.json",),
            ("window_sure_score", "rows"),
            _orient,
            deps=("orientation",),
            reads="orientation's wander recordings",
        ),
        Benchmark(
            "wander_stall",
            "how far the robot's box moves over the stall window on the recorded wanders",
            ("wander_stall.json",),
            ("stall_s", "stall_travel_m", "wander_v_mps", "stall_box_widths", "rows"),
            _orient,
            deps=("orientation",),
            reads="orientation's wander recordings",
        ),
        Benchmark(
            "orient_labels",
            "box-to-box heading labels against the true heading: interval, motion and size sweeps",
            ("orient_labels.json",),
            ("rooms",),
            _orient,
            deps=("orientation",),
            reads="orientation's wander recordings",
        ),
        Benchmark(
            "orient_confidence",
            "the orientation network's confidence and box size against its error",
            ("orient_confidence.json",),
            ("command", "model", "rooms"),
            _orient,
            deps=("orientation",),
            reads="orientation's default model trained on full data",
        ),
        Benchmark(
            "orient_mirror_average",
            "the heading network reading each crop alone and averaged with its mirror",
            ("orient_mirror_average.json",),
            ("deployments",),
            _orient,
            deps=("orientation",),
            reads="orientation's deployments and default model, or the deployments given",
        ),
        Benchmark(
            "spin_heading_labels",
            "heading labels fitted to the spins, against the truth",
            ("spin_heading_labels.json",),
            ("deployments",),
            _orient,
            deps=("orientation",),
            reads="orientation's deployments (spins, default model), or the deployments given",
        ),
        Benchmark(
            "orient_label_check",
            "rows with labels of their own scored on every row's test set",
            ("orient_label_check.json",),
            ("command", "rooms"),
            _orient,
            deps=("orientation",),
            reads="orientation's default and size-checked rows on full data",
        ),
        Benchmark(
            "orient_train_time",
            "clean training time of the default orientation model (and of the frozen-block "
            "option) on each room's wander",
            ("orient_train_time.json",),
            ("command", "machine", "models"),
            _orient,
            deps=("orientation",),
            reads="orientation's wander recording and labels",
        ),
        Benchmark(
            "reliability",
            "issue 24's soak: the page follows paths on sim serve in real time while camera, "
            "frozen-frame, router, perception and STOP-under-load faults are injected; zero "
            "on SIGTERM per command",
            ("reliability.json",),
            (
                "fuzz_cases",
                "fuzz_tracebacks",
                "http_5xx",
                "hangs",
                "stop_p99_ms_under_load",
                "zero_on_sigterm",
                "soak_minutes",
                "soak_faults",
                "soak_missed_stops",
                "soak_max_fault_to_zero_s",
                "soak_max_recording_loss_s",
            ),
            lambda ctx: ["--work", str(ctx.work / "bench_reliability"), *_orient(ctx)],
            deps=("orientation",),
            reads="orientation's office_1 deployment (detector, analysed model, spin recording)",
        ),
        Benchmark(
            "ros2_robots",
            "issue 25: follow drives sim serve over rmw_zenoh and over the bridge's wire, each "
            "watched by a peer decoding as that robot side does; the agent with the heavy "
            "modules blocked; an agent-only venv's size",
            ("ros2_robots.json",),
            (
                "agent_venv_mb",
                "agent_blocked_modules_ok",
                "msg_types",
                "rmw_zenoh_e2e_ok",
                "bridge_e2e_ok",
            ),
            lambda ctx: ["--work", str(ctx.work / "bench_ros2")],
            reads="the simulator; the package index, for the agent-only venv (full profile)",
        ),
        Benchmark(
            "base_detector",
            "issue 28: the base detector camservo ships, trained on the simulator's four "
            "robot shapes in every room (full: writes src/camservo/detect/assets)",
            ("base_detector.json",),
            ("pictures", "val_map50", "train_s"),
            lambda ctx: ["--work", str(ctx.work / "bench_base_detector")],
            reads="the simulator",
        ),
        Benchmark(
            "footage",
            "issue 28: camservo track on a 640x480 mp4 of the simulator: frames a second, "
            "frames in and out, none dropped (full: --deployment DIR, a trained one); a "
            "detector from 10 real pictures, scored on the rest of the set",
            ("footage.json",),
            ("track_fps_640x480", "track_dropped", "real_images"),
            lambda ctx: ["--work", str(ctx.work / "bench_footage")],
            reads="the simulator; on full and quick a trained deployment (--deployment); "
            "benchmarks/data/robocup_msl",
        ),
        Benchmark(
            "any_robot",
            "issue 27: robots of other shapes and sizes (longbot, turning about its rear "
            "axle; minibot), beside the turtlebot2 and the husky: spin labels against the "
            "truth, detector, heading labels per sector, heading error per sector, trials",
            ("any_robot.json",),
            ("robots", "command"),
            lambda ctx: ["--work", str(ctx.work / "bench_any_robot")],
            reads="the simulator",
        ),
        Benchmark(
            "multi_robot",
            "issue 29: several robots of the deployment's model in one room: the detector "
            "on all of them, active identification (each probed with a turn while the "
            "others hold still), crossing paths, and three robots wandering in one geofence",
            ("multi_robot.json",),
            ("detect", "identify", "crossing", "wander3", "identify_s", "command"),
            _orient,
            deps=("orientation",),
            reads="orientation's office_1 deployment, or --deployment (a camservo demo folder)",
        ),
        Benchmark(
            "deploy_time",
            "the demo's deployment on this CPU: wall time per step, the heading and path "
            "figures it deploys, and the default's training minutes and Table I medians",
            ("deploy_time.json",),
            ("machine", "demo_wall_s", "steps_s", "heading_median_deg_true", "orient_train_min"),
            lambda ctx: ["--work", str(ctx.work / "bench_deploy_time")],
            deps=("orient_train_time",),
            reads="the simulator; orient_train_time's and orientation's results",
        ),
    ]
}


def order(names: list[str] | None = None) -> list[str]:
    """The benchmarks named (all by default) with everything they depend on, each after
    its dependencies, otherwise in the registry's order."""
    wanted = list(BENCHMARKS) if names is None else names
    out: list[str] = []

    def visit(name: str, path: tuple[str, ...]) -> None:
        if name in path:
            raise ValueError(f"dependency cycle: {' -> '.join([*path, name])}")
        if name in out:
            return
        if name not in BENCHMARKS:
            raise KeyError(f"no benchmark named {name!r}; `python -m benchmarks list`")
        for dep in BENCHMARKS[name].deps:
            visit(dep, (*path, name))
        out.append(name)

    for name in wanted:
        visit(name, ())
    return out
