"""`camservo track` on a 640x480 video: frames a second, none dropped (issue 28's bar:
at least 25 frames a second on the build machine's 2 cores, 0 dropped).

A clip of the simulator (a robot driving a square in office_1) is recorded at 640x480,
written to an mp4, and tracked with `camservo.perception.track.track`, the library
function `camservo track` runs: every frame through the detector and the heading
network, the poses to CSV and MCAP. frames_in is the mp4's frame count, frames_out the
CSV's rows; track_dropped their difference (and the source's own count, 0 for a file).

    .venv/bin/python -m benchmarks.footage --profile full --deployment runs/demo/deployment

The full profile needs a trained deployment (--deployment: its detector.onnx and
orient/model); the tiny profile runs a stand-in perception instead (a fixed pose: it
measures decoding, the CSV and the MCAP, no network).

real_images (issue 28, item 4) trains a detector on 10 labelled real pictures and scores
it on the rest of the set (benchmarks/footage_parts/real_images.py). `--part` runs one
half and keeps the other's figures from the results file:

    .venv/bin/python -m benchmarks.footage --profile full --part real_images
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import shutil
import time
from pathlib import Path

import cv2

from benchmarks.common import add_profile_args, read_json, results_file, work_root, write_json
from benchmarks.footage_parts import real_images
from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.perception.track import TrackOptions, track
from camservo.sim.config import SimConfig
from camservo.sim.session import record
from camservo.types import Box, RobotPose

WIDTH_PX, HEIGHT_PX = 640, 480
PROFILES = {
    "tiny": {"seconds": 1.5, "fps": 20},
    "quick": {"seconds": 10.0, "fps": 30},
    "full": {"seconds": 20.0, "fps": 30},
}
# The detector's own defaults (from the base detector) on full, and beside them the same
# from random weights: the gain of the starting weights. The tiny profile only runs the
# path (a few steps on small crops, no bar on what it learned).
TINY_TRAINING = {"steps": 4, "crop_px": 64, "min_epoch_crops": 8, "min_val_map50": 0.0}
REAL_IMAGES = {
    "tiny": (TINY_TRAINING, {**TINY_TRAINING, "model": "yolov8n.yaml"}),
    "quick": ({"steps": 300}, None),
    "full": ({}, {"model": "yolov8n.yaml"}),
}


class FixedPose:
    """The tiny profile's perception: the same pose every frame, no network."""

    def reset(self) -> None:
        pass

    def observe(self, frame):
        return RobotPose(320.0, 240.0, 0.0, Box(300.0, 220.0, 340.0, 260.0), frame.t_s)


def make_clip(work: Path, seconds: float, fps: int) -> tuple[Path, int]:
    """A 640x480 mp4 of the simulator and its frame count."""
    bag, video = work / "clip_recording", work / "clip.mp4"
    shutil.rmtree(bag, ignore_errors=True)
    video.unlink(missing_ok=True)
    config = SimConfig.model_validate(
        {"room": "office_1", "camera": {"width_px": WIDTH_PX, "height_px": HEIGHT_PX, "fps": fps}}
    )
    record(config, seconds, "square", bag)
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), fps, (WIDTH_PX, HEIGHT_PX))
    n = 0
    with Recording(bag) as rec:
        for frame in rec.iter_frames():
            out.write(frame.image_bgr)
            n += 1
    out.release()
    return video, n


def measure(work: Path, profile: str, deployment: Path | None) -> dict[str, object]:
    settings = PROFILES[profile]
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    video, written = make_clip(work, settings["seconds"], settings["fps"])
    render_s = time.monotonic() - t0
    cap = cv2.VideoCapture(str(video))
    frames_in = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    out = work / "track"
    shutil.rmtree(out, ignore_errors=True)
    out.with_name("track.csv").unlink(missing_ok=True)
    if deployment is not None:
        deploy, perception, which = open_deployment(deployment), None, f"deployment {deployment}"
    else:
        deploy, perception, which = open_deployment(work), FixedPose(), "stand-in (fixed pose)"
    summary = track(deploy, str(video), out, TrackOptions(), perception=perception)
    with summary.csv_path.open() as f:
        frames_out = sum(1 for _ in csv.DictReader(f))
    return {
        "track_fps_640x480": round(summary.fps, 2),
        "track_dropped": max(0, frames_in - frames_out) + summary.dropped,
        "frames_in": frames_in,
        "frames_written_to_mp4": written,
        "frames_out": frames_out,
        "found_fraction": round(summary.found_fraction, 4),
        "track_seconds": round(summary.seconds, 3),
        "perception": which,
        "clip": {"width_px": WIDTH_PX, "height_px": HEIGHT_PX, **settings, "render_s": render_s},
        "profile": profile,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}",
        "command": f"python -m benchmarks.footage --profile {profile}"
        + (f" --deployment {deployment}" if deployment else ""),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--work", type=Path, help="default runs/bench_footage")
    parser.add_argument("--deployment", type=Path, help="a trained deployment (full, quick)")
    parser.add_argument("--part", choices=("all", "track", "real_images"), default="all")
    args = parser.parse_args(argv)
    if args.profile != "tiny" and args.deployment is None and args.part != "real_images":
        parser.error("--deployment DIR (a trained deployment) is needed but on --profile tiny")
    work = args.work or work_root(args.profile) / "bench_footage"
    path = results_file(args, "footage")
    results = read_json(path) if args.part != "all" and path.is_file() else {}
    if args.part in ("all", "track"):
        results |= measure(work, args.profile, args.deployment)
        print(
            f"track: {results['frames_out']}/{results['frames_in']} frames at "
            f"{results['track_fps_640x480']} frames/s, {results['track_dropped']} dropped"
        )
    if args.part in ("all", "real_images"):
        real = real_images.measure(work / "real_images", *REAL_IMAGES[args.profile])
        results["real_images"] = real
        print(
            f"real pictures: recall {real['recall50']}, precision {real['precision50']} on "
            f"{real['test_images']} pictures; 1080p whole frame {real['whole_frame_ms_1080p']} ms"
        )
    results.setdefault("real_images", None)
    write_json(path, results)
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
