"""Latency through the real path: MJPEG over HTTP in, ROS 2 cmd_vel over Zenoh out.

A recorded 640x480 wander (benchmarks/orientation.py's office_1) is replayed at 30 frames
a second by an MJPEG server in its own process, as an IP camera would send it; each
frame carries its number in a strip of black and white cells in its top-left corner.
The control loop (`camservo.control.run.run_follow`: OpenCV camera reader, windowed
YOLO and the orientation network on ONNX Runtime, safety, follower, limiter) connects to
it and to a Zenoh subscriber in a third process that stamps each TwistStamped's arrival.
Latency of a command = its arrival - the send time of the frame it answers; the loop
rate = answered frames per second. The replayed robot does not obey the commands, so
the safety corridor and confidence checks are relaxed here: this measures time only.

With --learner the heading network trains in the background meanwhile, as it does while
the robot wanders (camservo.orient.live): a thread feeds it the recorded wander's frames
and boxes as fast as it takes them, so that it trains all the time the loop runs.

    .venv/bin/python -m benchmarks.latency                 # 30 s, writes results/latency.json
    .venv/bin/python -m benchmarks.latency --learner       # results/latency_learner.json
    .venv/bin/python -m benchmarks.latency --profile tiny  # 3 s on orientation's tiny models
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import threading
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_rooms, results_file, work_root
from camservo.io.base import RobotLink
from camservo.types import Twist

CELL_PX, BITS = 8, 16
FULL = {"seconds": 30.0, "frames": 300}
PROFILES = {"full": FULL, "quick": FULL, "tiny": {"seconds": 3.0, "frames": 30}}


def stamp_number(image: np.ndarray, k: int) -> np.ndarray:
    out = image.copy()
    for b in range(BITS):
        out[:CELL_PX, b * CELL_PX : (b + 1) * CELL_PX] = 255 if (k >> b) & 1 else 0
    return out


def read_number(image: np.ndarray) -> int:
    cells = image[2 : CELL_PX - 2, : BITS * CELL_PX].reshape(CELL_PX - 4, BITS, CELL_PX, 3)
    bits = cells[:, :, 2:-2].mean(axis=(0, 2, 3)) > 127
    return int(sum(1 << b for b in range(BITS) if bits[b]))


def serve(
    recording: str, frames: int, fps: float, seconds: float, port_q, out: str, stop=None
) -> None:
    """The IP camera: publish frame k at k / fps and note when, for seconds or until stop."""
    from camservo.io.mjpeg import MjpegServer
    from camservo.io.recording import Recording
    from camservo.io.recording_format import encode_jpeg

    with Recording(Path(recording)) as rec:
        images = [rec.frame(i).image_bgr for i in range(frames)]
    server = MjpegServer()
    port_q.put(server.port)
    sent = []
    t0 = time.monotonic() + 1.0
    k = 0
    while time.monotonic() < t0 + seconds and not (stop is not None and stop.is_set()):
        jpeg = encode_jpeg(stamp_number(images[k % frames], k), 85).tobytes()
        delay = t0 + k / fps - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        server.publish_jpeg(jpeg)
        sent.append(time.monotonic())
        k += 1
    time.sleep(1.0)
    server.close()
    np.save(out, np.array(sent))


def subscribe(port: int, seconds: float, ready, out: str) -> None:
    """The robot: note when each TwistStamped arrives, and the wall time it carries."""
    from camservo.io.recording_format import camservo_typestore
    from camservo.io.ros2 import MSGTYPES
    from camservo.io.zenoh_link import ZenohConfig, open_session

    store = camservo_typestore()
    got = []

    def on_sample(sample) -> None:
        arrival = time.monotonic()
        msg = store.deserialize_cdr(bytes(sample.payload.to_bytes()), MSGTYPES["TwistStamped"])
        got.append((arrival, msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec))

    session = open_session(ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"]))
    sub = session.declare_subscriber("cmd_vel", on_sample)
    ready.set()
    time.sleep(seconds)
    sub.undeclare()
    session.close()
    np.save(out, np.array(got))


class NumberedPerception:
    """Reads each frame's number before the real perception sees the frame."""

    def __init__(self, inner) -> None:
        self.inner, self.current, self.tracker = inner, None, inner.tracker
        self.searched_whole: set[int] = set()  # frames the window detector searched whole

    def reset(self) -> None:
        self.inner.reset()

    def observe(self, frame):
        self.current = read_number(frame.image_bgr)
        before = getattr(self.inner.detector, "whole_frame_runs", 0)
        pose = self.inner.observe(frame)
        if getattr(self.inner.detector, "whole_frame_runs", 0) > before:
            self.searched_whole.add(self.current)
        return pose


class TimedLink(RobotLink):
    """Notes the wall-clock window of each send that answers a new frame."""

    def __init__(self, inner: RobotLink, perception: NumberedPerception) -> None:
        self.inner, self.perception, self.sends = inner, perception, []

    def send(self, twist):
        k, self.perception.current = self.perception.current, None
        before = time.time()
        sent = self.inner.send(twist)
        if k is not None:
            self.sends.append((k, before, time.time()))
        return sent

    def stop(self):
        return self.inner.stop()  # not a send that answers a frame

    def close(self) -> None:
        self.inner.close()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="default: ORIENT_WORK/office_1")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--model", default="full_AvgPool1FC")
    parser.add_argument("--seconds", type=float, help="default: the profile's (full: 30)")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--frames", type=int, help="recorded frames replayed (full: 300)")
    parser.add_argument("--zenoh-port", type=int, default=17447)
    parser.add_argument("--work", type=Path, help="default: runs/bench_latency")
    parser.add_argument(
        "--learner", action="store_true", help="the heading network trains in the background"
    )
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.seconds = args.seconds or prof["seconds"]
    args.frames = args.frames or prof["frames"]
    args.deployment = args.deployment or orient_rooms(args, ["office_1"])[0]
    args.work = args.work or work_root(args.profile) / "bench_latency"
    return args


def follow_step(work: Path, devices, perception, path, follow_cfg, safety, seconds: float):
    """The follow step on the devices for seconds, along `path` (written to a deployment
    of its own under work: the source deployment keeps its files)."""
    from camservo.config import write_json
    from camservo.control.step import FollowOptions, follow
    from camservo.paths import DeploymentPaths

    deploy = DeploymentPaths(work / "follow_deployment")
    write_json(path, deploy.path_file)
    options = FollowOptions(follow=follow_cfg, safety=safety, max_seconds=seconds, record=False)
    with devices:
        return follow(deploy, devices, options, perception=perception)


def live_run(args: argparse.Namespace, deploy, perception: NumberedPerception):
    """The replayed camera and the robot in their processes, and the loop between them:
    (the loop's summary, the timed link, frames the camera dropped)."""
    from camservo.control.config import SafetyConfig
    from camservo.control.path import ImagePath
    from camservo.io.camera import CameraConfig, OpenCvCamera
    from camservo.io.devices import AbsentOperator, Devices
    from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink

    ctx = mp.get_context("spawn")
    port_q, ready = ctx.Queue(), ctx.Event()
    total = args.seconds + 4.0
    recording, sent = str(deploy.wander_recording), str(args.work / "sent.npy")
    server = ctx.Process(target=serve, args=(recording, args.frames, args.fps, total, port_q, sent))
    robot = ctx.Process(
        target=subscribe, args=(args.zenoh_port, total + 3.0, ready, str(args.work / "got.npy"))
    )
    server.start()
    robot.start()
    try:
        port = port_q.get(timeout=120)
        ready.wait(timeout=60)
        camera = OpenCvCamera(CameraConfig(source=f"http://127.0.0.1:{port}/stream.mjpg"))
        zenoh = ZenohConfig(connect=[f"tcp/127.0.0.1:{args.zenoh_port}"], listen=[])
        link_cfg = ZenohLinkConfig(msg_type="TwistStamped", zenoh=zenoh, repeat_hz=10.0)
        link = TimedLink(ZenohRobotLink(link_cfg), perception)
        cfg = deploy.load_config()
        # One segment along the bottom edge: the replayed robot never reaches its end.
        w, h = cfg.sim.camera.width_px, cfg.sim.camera.height_px
        corners = [(10, h - 10), (w - 10, h - 10)]
        path = ImagePath(image_wh=(w, h), corners_px=corners, robot_size_px=60.0)
        # The checks that need an obeying robot at their most lenient (their maximums).
        relaxed = SafetyConfig(
            corridor_sizes=10.0, min_heading_confidence=0.0, give_up_s=600.0, stall_box_widths=0.0
        )
        devices = Devices(camera, link, AbsentOperator())
        time.sleep(1.0)  # the first frames: the reader connects
        summary = follow_step(
            args.work, devices, perception, path, cfg.follow, relaxed, args.seconds
        )
    finally:
        server.join(timeout=total + 30)
        robot.join(timeout=total + 30)
    return summary, link, camera.dropped


@contextmanager
def background_learner(deploy, work: Path):
    """A HeadingLearner kept busy with the recorded wander while the block runs; yields the
    list its statuses go to."""
    from camservo.io.recording import Recording
    from camservo.orient.live import HeadingLearner

    cfg = deploy.load_config()
    live = cfg.orient_live.model_copy(update={"round_s": 10.0, "min_minutes": 1e-3})
    learner = HeadingLearner(work / "live", cfg.orient, cfg.orient_labels, live)
    stop, statuses = threading.Event(), []

    def feed() -> None:
        with Recording(deploy.wander_recording) as rec:
            detections, commands = rec.detections(), dict(rec.commands())
            for i, frame in enumerate(rec.iter_frames()):
                while not stop.is_set() and learner._in.full():
                    time.sleep(0.05)  # as fast as it takes them, none dropped
                if stop.is_set():
                    return
                command = commands.get(frame.t_s) or Twist(0.0, 0.0)
                learner.add(frame, detections[i][1], command)
                statuses.extend(learner.poll())

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        yield statuses
    finally:
        stop.set()
        feeder.join(timeout=10)
        statuses.extend(learner.poll())
        learner.close()


def matched_latencies(link: TimedLink, perception: NumberedPerception, work: Path):
    """Per answered frame that a command can be matched to: (latency in ms, whether the
    window detector searched that frame whole)."""
    sent = np.load(work / "sent.npy")
    got = np.load(work / "got.npy")
    latencies, whole = [], []
    for k, before, after in link.sends:
        # The message published inside this send carries a stamp within [before, after].
        match = np.flatnonzero((got[:, 1] >= before - 1e-6) & (got[:, 1] <= after + 1e-6))
        if match.size and k < len(sent):
            latencies.append(got[match[0], 0] - sent[k])
            whole.append(k in perception.searched_whole)
    return 1000.0 * np.array(latencies), np.array(whole, dtype=bool), len(sent)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from camservo.deployment import open_deployment
    from camservo.perception.load import load_perception

    deploy = open_deployment(args.deployment)
    perception = NumberedPerception(load_perception(deploy, model_name=args.model))
    args.work.mkdir(parents=True, exist_ok=True)
    with background_learner(deploy, args.work) if args.learner else nullcontext([]) as rounds:
        summary, link, dropped = live_run(args, deploy, perception)
    lat_ms, whole, served = matched_latencies(link, perception, args.work)
    span_s = summary.seconds
    camera = deploy.load_config().sim.camera
    result = {
        "command": f"python -m benchmarks.latency --profile {args.profile}",
        "resolution": f"{camera.width_px}x{camera.height_px}",
        "fps": args.fps,
        "machine": f"{os.cpu_count()} CPU cores ({platform.machine()}), no GPU, Python "
        f"{platform.python_version()}",
        "loop_hz": len(link.sends) / span_s if span_s > 0 else 0.0,
        "answered_frames": len(link.sends),
        "matched_commands": int(lat_ms.size),
        "frames_served": served,
        "p50_ms": float(np.percentile(lat_ms, 50)),
        "p99_ms": float(np.percentile(lat_ms, 99)),
        "max_ms": float(lat_ms.max()),
        "camera_dropped": dropped,
        "whole_frame_searches": int(whole.sum()),
        "p50_ms_whole_frame_search": float(np.median(lat_ms[whole])) if whole.any() else None,
        "p99_ms_window_only": float(np.percentile(lat_ms[~whole], 99)) if (~whole).any() else None,
        "seconds": span_s,
    }
    if args.learner:
        result["learner_rounds"] = len(rounds)
        result["learner_last_val_median_deg"] = rounds[-1].val_median_deg if rounds else None
    name = "latency_learner" if args.learner else "latency"
    results_file(args, name).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
