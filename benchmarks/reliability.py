"""Reliability (issue 24): a soak with injected faults, and zero on SIGTERM.

The soak: `camservo sim serve` runs the simulator in real time; between it and the
operator's page (`camservo gui`, in its own process, the deployment's perception) sit
the faults' handles: a camera relay (benchmarks/reliability_parts/relay.py) on the
MJPEG stream and a Zenoh router process on the commands (the page and the robot's
monitor are its clients). The page follows out-and-back paths drawn from where the
robot stands, and once a period one fault is injected, in turn: the camera stream cut
and restored, the frames frozen, the router killed and restarted, the perception
stalled, a STOP under a flood of heavy requests. Each fault's time to zero is measured
at the robot, then the run must go on (a new follow run where the last one ended). At
the end the page gets SIGTERM while driving, then spin, wander, follow and the robot
agent each in turn; every follow run's recording is read back and compared with the
run's wall time. docs/results/reliability.md says how each figure is defined.

    .venv/bin/python -m benchmarks.reliability                # 20 min, results/reliability.json
    .venv/bin/python -m benchmarks.reliability --profile quick  # 5 min, one fault of each kind
    .venv/bin/python -m benchmarks.reliability --profile tiny   # a smoke run on the tiny models
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import yaml

from benchmarks.common import add_profile_args, orient_rooms, results_file, work_root
from benchmarks.orientation_profiles import PROFILES as ORIENT_PROFILES
from benchmarks.orientation_profiles import run_name
from benchmarks.reliability_parts import measure
from benchmarks.reliability_parts.fuzz import run_fuzz
from benchmarks.reliability_parts.gui import GuiClient
from benchmarks.reliability_parts.monitor import Monitor
from benchmarks.reliability_parts.perception import FLAG_ENV
from benchmarks.reliability_parts.procs import (
    Children,
    Router,
    endpoint,
    free_port,
    start_sim_serve,
)
from benchmarks.reliability_parts.recordings import recording_losses
from benchmarks.reliability_parts.relay import MjpegRelay
from benchmarks.reliability_parts.sigterm import command_runs, robot_agent_run, terminate_driving
from benchmarks.reliability_parts.soak import KINDS, Bounds, Rig, Soak, Timing

PERCEPTION = "benchmarks.reliability_parts.perception:stallable"
PROFILES = {
    "full": {
        "soak_s": 1200.0,
        "period_s": 60.0,
        "kinds": KINDS,
        "timing": Timing(),
        "fuzz_timeout_s": 3600.0,
    },
    "quick": {
        "soak_s": 300.0,
        "period_s": 60.0,
        "kinds": KINDS,
        "timing": Timing(),
        "fuzz_timeout_s": 1800.0,
    },
    # The tiny models barely see the robot: their checks of confidence, corridor and
    # stall are off, so that it drives at all. The fuzz suite (minutes) is not run.
    "tiny": {
        "soak_s": 24.0,
        "period_s": 12.0,
        "kinds": ("camera_restart", "stop_flood"),
        "timing": Timing(
            hold_s=1.5, settle_s=15.0, recover_s=15.0, flood_lead_s=0.5, flood_workers=4
        ),
        "safety": {"min_heading_confidence": 0.0, "corridor_sizes": 10.0, "stall_box_widths": 0},
        "fuzz_timeout_s": None,
    },
}
SIGTERM_COMMANDS = ("spin", "wander", "follow")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="default: ORIENT_WORK/office_1")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument(
        "--model", help="orient/MODEL (default: the model orientation.py's profile analyses)"
    )
    parser.add_argument("--work", type=Path, help="default: runs/bench_reliability")
    parser.add_argument("--minutes", type=float, help="the soak's length (profile's default)")
    args = parser.parse_args(argv)
    args.deployment = args.deployment or orient_rooms(args, ["office_1"])[0]
    if args.model is None:  # a deployment of the demo has one model, orient/model
        analysed = run_name("full", ORIENT_PROFILES[args.profile]["analysed_model"])
        args.model = analysed if (args.deployment / "orient" / analysed).is_dir() else "model"
    args.work = args.work or work_root(args.profile) / "bench_reliability"
    return args


def prepare_deployment(source: Path, model: str, root: Path, router: str, profile: dict) -> dict:
    """A deployment of the benchmark's own that borrows source's detector and model
    (links: nothing is written into source); its robot is a Zenoh client of the router.
    Returns its config."""
    cfg = yaml.safe_load((source / "deployment.yaml").read_text()) or {}
    robot = cfg.setdefault("devices", {}).setdefault("robot", {})
    robot["zenoh"] = {**robot.get("zenoh", {}), "mode": "client", "connect": [router]}
    robot["zenoh"]["listen"] = []
    cfg["safety"] = {**cfg.get("safety", {}), **profile.get("safety", {})}
    (root / "orient").mkdir(parents=True)
    (root / "detector").symlink_to((source / "detector").resolve())
    (root / "orient" / "model").symlink_to((source / "orient" / model).resolve())
    for part in ("wander/geofence.json", "spin/rotation.json"):
        if (source / part).is_file():
            (root / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source / part, root / part)
    if (source / "spin" / "recording").is_dir():  # the page's spin panel reads it
        (root / "spin").mkdir(exist_ok=True)
        (root / "spin" / "recording").symlink_to((source / "spin" / "recording").resolve())
    (root / "deployment.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return cfg


@contextlib.contextmanager
def exit_on_sigterm() -> Iterator[None]:
    """SIGTERM as SystemExit, so that every child is ended on the way out."""

    def handle(signum, frame) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def start_rig(
    args, prof: dict, children: Children, stack: contextlib.ExitStack, work: Path
) -> tuple[Rig, dict, str]:
    """The simulator, the router, the monitor, the relay and the page, each closed by
    children or stack; (rig, the deployment's config, the simulator's camera URL)."""
    sim_port, router_port = free_port(), free_port()
    router_ep = endpoint(router_port)
    deploy = work / "deployment"
    cfg = prepare_deployment(args.deployment, args.model, deploy, router_ep, prof)
    sim_yaml = work / "sim.yaml"
    sim_yaml.write_text(yaml.safe_dump(cfg["sim"]))
    camera_url = start_sim_serve(children, sim_yaml, free_port(), sim_port)
    router = Router(children, router_port, [endpoint(sim_port)])
    monitor = stack.enter_context(contextlib.closing(Monitor(router_ep, endpoint(sim_port))))
    relay = stack.enter_context(contextlib.closing(MjpegRelay(camera_url)))
    gui_port, flag = free_port(), work / "stall.flag"
    gui_args = ["gui", "-d", str(deploy), "--port", str(gui_port), "--camera", relay.url]
    gui_args += ["--zenoh-connect", router_ep, "--perception", PERCEPTION]
    gui_child = children.cli("gui", gui_args, **{FLAG_ENV: str(flag)})
    gui = stack.enter_context(contextlib.closing(GuiClient(f"http://127.0.0.1:{gui_port}")))
    state = gui.wait_ready(120.0, alive=lambda: gui_child.running)
    fence = None
    if (deploy / "wander" / "geofence.json").is_file():
        fence = json.loads((deploy / "wander" / "geofence.json").read_text())["polygon_px"]
    rig = Rig(relay, router, monitor, gui, gui_child, flag, tuple(state["image_wh"]), fence)
    return rig, cfg, camera_url


def soak_faults(soak: Soak, prof: dict, soak_s: float) -> None:
    n = max(1, int(soak_s // prof["period_s"]))
    ok, _ = soak.drive(prof["timing"].settle_s * 2)
    print(f"reliability: soak of {soak_s / 60:.1f} min, {n} faults; driving: {ok}", flush=True)
    for k in range(n):
        kind = prof["kinds"][k % len(prof["kinds"])]
        soak.wait(soak.t0_s + (k + 0.5) * prof["period_s"] - time.monotonic())
        record = soak.fault(kind)
        print(f"  fault {k + 1}/{n} {json.dumps(record)[:400]}", flush=True)
    soak.wait(soak.t0_s + soak_s - time.monotonic())


def sigterm_deployments(args, prof: dict, work: Path, router: str) -> dict[str, Path]:
    out = {}
    for name in SIGTERM_COMMANDS:
        root = work / f"sigterm_{name}"
        prepare_deployment(args.deployment, args.model, root, router, prof)
        if name == "spin":  # it records a spin recording of its own
            (root / "spin" / "recording").unlink(missing_ok=True)
        out[name] = root
    return out


def draw_path_here(soak: Soak):
    """Before each command: for follow, a path file from where the robot stands."""

    def prepare(name: str, deploy: Path) -> None:
        if name == "follow":
            corners, size_px = soak.path_here(legs=6)
            path = {"image_wh": list(soak.rig.image_wh), "corners_px": corners}
            (deploy / "follow").mkdir(exist_ok=True)
            path_file = deploy / "follow" / "path.json"
            path_file.write_text(json.dumps({**path, "robot_size_px": size_px}))

    return prepare


def run(args, prof: dict, children: Children, stack: contextlib.ExitStack, work: Path) -> dict:
    rig, cfg, camera_url = start_rig(args, prof, children, stack, work)
    bounds = Bounds(
        frame_timeout_s=cfg.get("safety", {}).get("frame_timeout_s", 0.5),
        link_watchdog_s=cfg["devices"]["robot"].get("watchdog_s", 0.5),
        robot_timeout_s=0.5,  # camservo.sim.serve.ServeConfig.timeout_s
    )
    soak = Soak(rig, bounds, prof["timing"])
    soak_s = args.minutes * 60.0 if args.minutes else prof["soak_s"]
    soak_faults(soak, prof, soak_s)
    soak_minutes = (time.monotonic() - soak.t0_s) / 60.0
    soak.drive(prof["timing"].settle_s)
    zero = {"gui": terminate_driving(rig.monitor, rig.gui_child, time.monotonic() - 0.5, 30.0)}
    term_at_s = zero["gui"].pop("term_at_s", None)
    if soak.runs and soak.runs[-1].ended_s is None and term_at_s is not None:
        soak.runs[-1].ended_s, soak.runs[-1].state = term_at_s, "ended by the page's SIGTERM"
    timeout_s = 60.0 if args.profile == "tiny" else 120.0
    router = endpoint(rig.router.port)
    deploys = sigterm_deployments(args, prof, work, router)
    prepare = draw_path_here(soak)
    zero |= command_runs(children, rig.monitor, camera_url, router, deploys, prepare, timeout_s)
    zero["robot-agent"] = robot_agent_run(children, timeout_s)
    for row in zero.values():
        row.pop("term_at_s", None)
    rig.monitor.save(work / "monitor.npz")
    fps = float(cfg["sim"].get("camera", {}).get("fps", 10.0))
    losses = recording_losses(
        work / "deployment", soak.runs, rig.relay.delivered_s, soak.stalls, 3.0 / fps
    )
    return summary(soak, soak_minutes, zero, losses)


def summary(soak: Soak, soak_minutes: float, zero: dict, losses: list[dict]) -> dict:
    faults = soak.faults
    missed = [f for f in faults if not within_bound(f)]
    times = [f["fault_to_zero_s"] if f["fault_to_zero_s"] is not None else f["hold_s"]
             for f in faults]  # fmt: skip
    per_kind = {}
    for kind in KINDS:
        mine = [f for f in faults if f["kind"] == kind]
        if mine:
            measured = [f["fault_to_zero_s"] for f in mine if f["fault_to_zero_s"] is not None]
            per_kind[kind] = {
                "faults": len(mine),
                "bound_s": mine[0]["bound_s"],
                "max_fault_to_zero_s": max(measured) if measured else None,
                "missed_stops": sum(not within_bound(f) for f in mine),
                "recovered": sum(bool(f["recovered"]) for f in mine),
                "run_went_on": sum(bool(f["run_went_on"]) for f in mine),
            }
    return {
        "stop_p99_ms_under_load": measure.percentile(soak.stop_answers_ms, 99),
        "stop_p50_ms_under_load": measure.percentile(soak.stop_answers_ms, 50),
        "stop_requests_under_load": len(soak.stop_answers_ms),
        "zero_on_sigterm": {name: r["zero"] for name, r in zero.items()},
        "zero_on_sigterm_detail": zero,
        "soak_minutes": round(soak_minutes, 2),
        "soak_faults": len(faults),
        "soak_missed_stops": len(missed),
        "soak_max_fault_to_zero_s": max(times) if times else None,
        "soak_max_recording_loss_s": max((r["loss_s"] for r in losses), default=None),
        "soak_unrecovered": sum(not f["recovered"] for f in faults),
        # A STOP ends its run by design; of the other faults, those whose run did not go
        # on by itself (the benchmark started a new one).
        "soak_runs_ended_by_faults": sum(
            not f["run_went_on"] for f in faults if f["kind"] != "stop_flood"
        ),
        "soak_runs": len(soak.runs),
        "per_kind": per_kind,
        "faults": faults,
        "recordings": losses,
    }


def within_bound(fault: dict, slack_s: float = 0.1) -> bool:
    """The issue's bar: zero within the fault's bound plus slack_s (a robot that was not
    moving when the fault began is within it)."""
    z = fault["fault_to_zero_s"]
    return z is not None and z <= fault["bound_s"] + slack_s


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    prof = PROFILES[args.profile]
    work = args.work
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    t0 = time.monotonic()
    with exit_on_sigterm(), Children(work) as children, contextlib.ExitStack() as stack:
        soak = run(args, prof, children, stack, work)
    result = {
        "command": f"python -m benchmarks.reliability --profile {args.profile}",
        "profile": args.profile,
        "deployment": str(args.deployment),
        "model": args.model,
        "machine": f"{os.cpu_count()} CPU cores ({platform.machine()}), no GPU, Python "
        f"{platform.python_version()}",
        "load_1min_at_end": os.getloadavg()[0],
        **run_fuzz(work, prof["fuzz_timeout_s"]),
        **soak,
        "wall_s": round(time.monotonic() - t0, 1),
    }
    out = results_file(args, "reliability")
    out.write_text(json.dumps(result, indent=2) + "\n")
    brief = {k: v for k, v in result.items() if k not in ("faults", "recordings")}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
