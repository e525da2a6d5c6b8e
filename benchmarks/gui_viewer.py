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

    .venv/bin/python benchmarks/gui_viewer.py       # 2 x 20 s, writes results/gui.json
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

from latency import serve

RESULTS = Path(__file__).parent / "results"
CLIENT = {"X-Camservo-Client": "benchmark"}


def robot(port: int, seconds: float, ready) -> None:
    """The robot: a Zenoh peer that takes the commands (and does nothing with them)."""
    from camservo.io.zenoh_link import ZenohConfig, open_session

    session = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    sub = session.declare_subscriber("cmd_vel", lambda sample: None)
    ready.set()
    time.sleep(seconds)
    sub.undeclare()
    session.close()


def bench_deployment(source: Path, model: str, work: Path) -> Path:
    """A deployment that borrows the source's detector and orientation model (links),
    with a path along the bottom edge and the checks that need an obeying robot off."""
    root = work / "deploy"
    (root / "orient").mkdir(parents=True)
    (root / "detector").symlink_to((source / "detector").resolve())
    (root / "orient" / "model").symlink_to((source / "orient" / model).resolve())
    cfg = yaml.safe_load((source / "deployment.yaml").read_text()) or {}
    cfg["safety"] = {
        **cfg.get("safety", {}),
        "corridor_sizes": 1e6,
        "min_heading_confidence": 0.0,
        "give_up_s": 1e6,
        "stall_box_widths": 0.0,
    }
    (root / "deployment.yaml").write_text(yaml.safe_dump(cfg))
    (root / "follow").mkdir()
    path = {"image_wh": [640, 480], "corners_px": [[10, 470], [630, 470]]}
    (root / "follow" / "path.json").write_text(json.dumps(path))
    return root


def follow_once(url: str, seconds: float) -> dict:
    r = httpx.post(f"{url}/api/steps/follow", json={"max_seconds": seconds}, headers=CLIENT)
    r.raise_for_status()
    while True:
        time.sleep(0.5)
        run = httpx.get(f"{url}/api/steps").json()["current"]
        if run["state"] != "running":
            return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deployment", type=Path, default=Path("runs/bench_orient/full/office_1"))
    parser.add_argument("--model", default="full_AvgPool1FC")
    parser.add_argument("--seconds", type=float, default=20.0, help="each of the two runs")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--frames", type=int, default=300, help="recorded frames replayed")
    parser.add_argument("--zenoh-port", type=int, default=17457)
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    from camservo.gui.browser import launch_chromium
    from camservo.gui.server import ServerThread, open_session

    work = Path(tempfile.mkdtemp(prefix="camservo-gui-bench-"))
    root = bench_deployment(args.deployment, args.model, work)
    ctx = mp.get_context("spawn")
    port_q, ready = ctx.Queue(), ctx.Event()
    total = 2 * args.seconds + 40.0
    recording = str(args.deployment / "wander" / "recording")
    server = ctx.Process(
        target=serve,
        args=(recording, args.frames, args.fps, total, port_q, str(work / "sent.npy")),
    )
    peer = ctx.Process(target=robot, args=(args.zenoh_port, total + 3.0, ready))
    server.start()
    peer.start()
    runs: dict[str, dict] = {}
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
            runs["without"] = follow_once(web.url, args.seconds)
            with sync_playwright() as p:
                browser = launch_chromium(p)
                page = browser.new_page(viewport={"width": 1280, "height": 760})
                page.goto(web.url + "/")
                page.wait_for_function("window.camservoView.frames >= 10", timeout=30000)
                f0, t0 = page.evaluate("window.camservoView.frames"), time.monotonic()
                runs["with"] = follow_once(web.url, args.seconds)
                f1, t1 = page.evaluate("window.camservoView.frames"), time.monotonic()
                page.screenshot(path=str(work / "viewer.png"))
                browser.close()
            runs["with"]["view_fps"] = (f1 - f0) / (t1 - t0)
        finally:
            web.close()
            session.close()
    finally:
        server.join(timeout=total + 30)
        peer.join(timeout=total + 30)

    def hz(run: dict) -> float:
        return run["result"]["frames"] / run["result"]["seconds"]

    result = {
        "command": "python benchmarks/gui_viewer.py",
        "machine": f"{os.cpu_count()} CPU cores ({platform.machine()}), no GPU, Python "
        f"{platform.python_version()}",
        "load_1min_at_end": os.getloadavg()[0],  # other work on the cores shows here
        "resolution": "640x480",
        "camera_fps": args.fps,
        "seconds_each": args.seconds,
        "loop_hz_without_viewer": hz(runs["without"]),
        "loop_hz_with_viewer": hz(runs["with"]),
        "view_fps": runs["with"]["view_fps"],
        "frames_without_viewer": runs["without"]["result"]["frames"],
        "frames_with_viewer": runs["with"]["result"]["frames"],
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "gui.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
