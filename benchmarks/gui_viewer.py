"""Does a browser watching the live view slow the control loop? The loop rate without and
with a viewer, and the frames a second the viewer received.

As in benchmarks/latency.py, a recorded 640x480 wander is replayed at 30 frames a second
by an MJPEG server in its own process and a Zenoh subscriber in a third process stands
for the robot. A `camservo gui` session (OpenCvCamera on the replay, ZenohRobotLink to
the subscriber, uvicorn on 127.0.0.1) runs the follow step through its HTTP API with the
deployment's real perception (windowed YOLO and the orientation network on ONNX
Runtime), twice: once with no page open, once with headless chromium (Playwright) on the
page, pulling the live view over loopback. The replayed robot does not obey, so the
safety corridor and confidence checks are relaxed: this measures rates only.

    .venv/bin/python -m benchmarks.gui_viewer         # 2 x 20 s, writes results/gui.json
    .venv/bin/python -m benchmarks.gui_viewer --profile tiny   # 2 x 2 s, tiny models
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import httpx
import yaml

from benchmarks.common import add_profile_args, orient_rooms, results_file
from benchmarks.latency import serve

CLIENT = {"X-Camservo-Client": "benchmark"}
FULL = {"seconds": 20.0, "frames": 300}
PROFILES = {"full": FULL, "quick": FULL, "tiny": {"seconds": 2.0, "frames": 30}}


def robot(port: int, seconds: float, ready, stop) -> None:
    """The robot: a Zenoh peer that takes the commands (and does nothing with them)."""
    from camservo.io.zenoh_link import ZenohConfig, open_session

    session = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    sub = session.declare_subscriber("cmd_vel", lambda sample: None)
    ready.set()
    stop.wait(seconds)
    sub.undeclare()
    session.close()


def bench_deployment(source: Path, model: str, work: Path) -> Path:
    """A deployment that borrows the source's detector and orientation model (links),
    with a path along the bottom edge and the checks that need an obeying robot off."""
    root = work / "deploy"
    (root / "orient").mkdir(parents=True)
    (root / "detector").symlink_to((source / "detector").resolve())
    (root / "orient" / "model").symlink_to((source / "orient" / model).resolve())
    cfg = read_yaml(source / "deployment.yaml")
    cfg["safety"] = {
        **cfg.get("safety", {}),
        "corridor_sizes": 10.0,  # the most lenient the schema allows
        "min_heading_confidence": 0.0,
        "give_up_s": 600.0,
        "stall_box_widths": 0.0,
    }
    (root / "deployment.yaml").write_text(yaml.safe_dump(cfg))
    (root / "follow").mkdir()
    w, h = image_wh(cfg)
    path = {"image_wh": [w, h], "corners_px": [[10, h - 10], [w - 10, h - 10]]}
    (root / "follow" / "path.json").write_text(json.dumps(path))
    return root


def read_yaml(path: Path) -> dict:
    return yaml.safe_load(path.read_text()) or {}


def image_wh(cfg: dict) -> tuple[int, int]:
    """The recording's picture size, as the source deployment's YAML gives it."""
    camera = cfg.get("sim", {}).get("camera", {})
    return int(camera.get("width_px", 640)), int(camera.get("height_px", 480))


def follow_once(url: str, seconds: float) -> dict:
    r = httpx.post(f"{url}/api/steps/follow", json={"max_seconds": seconds}, headers=CLIENT)
    r.raise_for_status()
    while True:
        time.sleep(0.5)
        run = httpx.get(f"{url}/api/steps").json()["current"]
        if run["state"] == "failed":
            raise SystemExit(f"the follow step failed: {run['message']}")
        if run["state"] != "running":
            return run


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="default: ORIENT_WORK/office_1")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--model", default="full_AvgPool1FC")
    parser.add_argument("--seconds", type=float, help="each of the two runs (full: 20)")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--frames", type=int, help="recorded frames replayed (full: 300)")
    parser.add_argument("--zenoh-port", type=int, default=17457)
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.seconds = args.seconds or prof["seconds"]
    args.frames = args.frames or prof["frames"]
    args.deployment = args.deployment or orient_rooms(args, ["office_1"])[0]
    return args


def with_and_without_viewer(url: str, seconds: float, work: Path) -> dict[str, dict]:
    """The follow step through the page's API twice: no page open, then a browser on it."""
    from playwright.sync_api import sync_playwright

    from camservo.gui.browser import launch_chromium

    runs = {"without": follow_once(url, seconds)}
    with sync_playwright() as p:
        browser = launch_chromium(p)
        page = browser.new_page(viewport={"width": 1280, "height": 760})
        page.goto(url + "/")
        page.wait_for_function("window.camservoView.frames >= 10", timeout=30000)
        f0, t0 = page.evaluate("window.camservoView.frames"), time.monotonic()
        runs["with"] = follow_once(url, seconds)
        f1, t1 = page.evaluate("window.camservoView.frames"), time.monotonic()
        page.screenshot(path=str(work / "viewer.png"))
        browser.close()
    runs["with"]["view_fps"] = (f1 - f0) / (t1 - t0)
    return runs


def live_runs(args: argparse.Namespace, root: Path, work: Path) -> dict[str, dict]:
    """The replayed camera and the robot in their processes, a `camservo gui` session on
    them, and the two runs."""
    from camservo.gui.server import ServerThread, open_session

    ctx = mp.get_context("spawn")
    port_q, ready, stop = ctx.Queue(), ctx.Event(), ctx.Event()
    total = 2 * args.seconds + 40.0  # at most: both stop once the runs are done
    recording = str(args.deployment / "wander" / "recording")
    server = ctx.Process(
        target=serve,
        args=(recording, args.frames, args.fps, total, port_q, str(work / "sent.npy"), stop),
    )
    peer = ctx.Process(target=robot, args=(args.zenoh_port, total + 3.0, ready, stop))
    server.start()
    peer.start()
    try:
        port = port_q.get(timeout=120)
        ready.wait(timeout=60)
        session = open_session(
            root,
            camera=f"http://127.0.0.1:{port}/stream.mjpg",
            zenoh_connect=[f"tcp/127.0.0.1:{args.zenoh_port}"],
        )
        web = ServerThread(session.app)
        try:
            time.sleep(2.0)  # the reader connects, the first frames arrive
            return with_and_without_viewer(web.url, args.seconds, work)
        finally:
            web.close()
            session.close()
    finally:
        stop.set()
        server.join(timeout=total + 30)
        peer.join(timeout=total + 30)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="camservo-gui-bench-"))
    root = bench_deployment(args.deployment, args.model, work)
    runs = live_runs(args, root, work)

    def hz(run: dict) -> float:
        return run["result"]["frames"] / run["result"]["seconds"]

    result = {
        "command": f"python -m benchmarks.gui_viewer --profile {args.profile}",
        "machine": f"{os.cpu_count()} CPU cores ({platform.machine()}), no GPU, Python "
        f"{platform.python_version()}",
        "load_1min_at_end": os.getloadavg()[0],  # other work on the cores shows here
        "resolution": "{}x{}".format(*image_wh(read_yaml(root / "deployment.yaml"))),
        "camera_fps": args.fps,
        "seconds_each": args.seconds,
        "loop_hz_without_viewer": hz(runs["without"]),
        "loop_hz_with_viewer": hz(runs["with"]),
        "view_fps": runs["with"]["view_fps"],
        "frames_without_viewer": runs["without"]["result"]["frames"],
        "frames_with_viewer": runs["with"]["result"]["frames"],
    }
    results_file(args, "gui").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
