"""`track`: the deployment's perception on footage, with no robot, every frame, poses out.

The deployment's detector and heading network (or a stand-in) see every frame of a video
file, an image folder or a bag's image topic, in order, as fast as they run: none is
dropped, whatever the footage's own frame rate. A live camera hands out its newest frame
instead, and the frames it had to drop are counted. Out come, beside each other:

- PREFIX.csv: one row per frame (columns `CSV_COLUMNS`; empty where the robot is not
  seen);
- PREFIX/ (a rosbag2 bag in MCAP storage, PREFIX/PREFIX.mcap inside, which Foxglove and
  `ros2 bag` open): the image as a JPEG CompressedImage, and each frame's pose as
  `foxglove_msgs/msg/ImageAnnotations` and `vision_msgs/msg/Detection2DArray`
  (`camservo.io.annotations`), all stamped with the frame's stamp.

Stamps: the footage's own timeline for files (a video's or an image folder's
`start_s + index / fps`, from options.start_s, 0 by default; a bag's header stamps);
the wall clock (ROS time) for a live camera.
"""

from __future__ import annotations

import contextlib
import csv
import queue
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pydantic import Field

from camservo.config import ConfigModel
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Progress, Result, ignore
from camservo.interrupt import stop_on_signals
from camservo.io.annotations import (
    ANNOTATIONS_TOPIC,
    DETECTIONS_TOPIC,
    add_annotation_connections,
    encode_annotations,
    encode_detections,
)
from camservo.io.footage import Footage, open_footage
from camservo.io.recording_format import (
    BAG_VERSION,
    IMAGE_FRAME_ID,
    IMAGE_MSGTYPE,
    IMAGE_TOPIC,
    camservo_typestore,
    encode_frame,
)
from camservo.paths import DeploymentPaths
from camservo.perception.load import load_perception
from camservo.perception.pose import Perception
from camservo.types import Frame, RobotPose

STEP = "track"
CSV_COLUMNS = (
    "frame_index",
    "t_s",
    "found",
    "u_px",
    "v_px",
    "phi_rad",
    "box_u1_px",
    "box_v1_px",
    "box_u2_px",
    "box_v2_px",
    "detection_score",
    "heading_confidence",
)
PROGRESS_EVERY_S = 0.5
PREFETCH_FRAMES = 8  # decoded ahead on a thread while perception runs; never dropped


class TrackOptions(ConfigModel):
    topic: str | None = Field(None, description="a bag's image topic (the only one if unset)")
    max_frames: int | None = Field(None, ge=1, description="stop after this many frames")
    start_s: float = Field(0.0, ge=0, description="a video's or image folder's first stamp")
    image_fps: float = Field(30.0, gt=0, le=1000, description="an image folder's frame rate")
    jpeg_quality: int = Field(90, ge=0, le=100, description="of the images in the MCAP")
    point: str = Field("centre", pattern="^(centre|bottom_centre)$", description="robot's point")


@dataclass
class TrackSummary:
    source: str
    csv_path: Path
    bag_path: Path
    frames: int = 0
    found: int = 0
    seconds: float = 0.0
    dropped: int = 0  # a live camera's frames never read; 0 for a file or a bag
    skipped: int = 0  # a bag's messages that did not decode
    live: bool = False
    interrupted: bool = False

    @property
    def found_fraction(self) -> float:
        return self.found / self.frames if self.frames else 0.0

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    @property
    def mcap_path(self) -> Path:
        return self.bag_path / f"{self.bag_path.name}.mcap"


def outputs(out: Path) -> tuple[Path, Path]:
    """(CSV file, bag folder) of the prefix out; refused when either exists."""
    out = Path(out)
    csv_path, bag_path = out.with_name(out.name + ".csv"), out
    for path in (csv_path, bag_path):
        if path.exists():
            raise CamservoError(f"{path}: already exists, refusing to overwrite it")
    return csv_path, bag_path


def track(
    deploy: DeploymentPaths,
    source: str,
    out: Path,
    options: TrackOptions = TrackOptions(),  # noqa: B008 - frozen
    events: EventSink = ignore,
    perception: Perception | None = None,
) -> TrackSummary:
    """Run the deployment's perception on every frame of source; write out.csv and out/.

    perception: the deployment's trained models unless given (a stand-in for tests)."""
    csv_path, bag_path = outputs(out)
    # The footage first: a wrong path or topic is told before the models load.
    with open_footage(source, options.topic, options.start_s, options.image_fps) as footage:
        if perception is None:
            perception = load_perception(deploy, options.point)
        perception.reset()
        events(Message(STEP, f"tracking {footage.describe()} -> {csv_path} and {bag_path}/"))
        summary = TrackSummary(source, csv_path, bag_path, live=footage.live)
        bag_path.parent.mkdir(parents=True, exist_ok=True)
        with PoseWriter(csv_path, bag_path, options.jpeg_quality) as writer:
            _run(footage, perception, writer, options, summary, events)
        summary.dropped, summary.skipped = footage.dropped, footage.skipped
    events(Result(STEP, figures(summary), describe(summary)))
    return summary


def _run(
    footage: Footage,
    perception: Perception,
    writer: PoseWriter,
    options: TrackOptions,
    summary: TrackSummary,
    events: EventSink,
) -> None:
    t0 = last_report = time.monotonic()
    frames = iter(footage) if footage.live else prefetched(footage, PREFETCH_FRAMES)
    # Closed before the footage is: the reader thread must stop reading it first.
    with stop_on_signals() as stop, contextlib.closing(frames):
        for frame in frames:
            pose = perception.observe(frame)
            writer.write(frame, pose)
            summary.frames += 1
            summary.found += pose is not None
            now = time.monotonic()
            summary.seconds = now - t0
            if now - last_report >= PROGRESS_EVERY_S:
                last_report = now
                events(Progress(STEP, "frames", summary.frames, footage.total_frames))
            if stop.requested or summary.frames == options.max_frames:
                summary.interrupted = stop.requested
                break
    summary.seconds = time.monotonic() - t0


def prefetched(footage: Footage, depth: int) -> Iterator[Frame]:
    """The footage's frames, decoded up to depth ahead on a thread (OpenCV and rosbags
    decode without the GIL); the queue blocks, so no frame is ever dropped. An error of
    the reader is raised here, in order."""
    frames: queue.Queue[Frame | BaseException | None] = queue.Queue(maxsize=depth)
    done = threading.Event()

    def put(item: Frame | BaseException | None) -> bool:
        while not done.is_set():
            try:
                frames.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        try:
            for frame in footage:
                if not put(frame):
                    return
            put(None)
        except BaseException as exc:  # handed to the consumer, which raises it
            put(exc)

    reader = threading.Thread(target=read, name="footage-reader", daemon=True)
    reader.start()
    try:
        while (item := frames.get()) is not None:
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        done.set()
        reader.join(timeout=5.0)


class PoseWriter:
    """One CSV row and one image, ImageAnnotations and Detection2DArray per frame."""

    def __init__(self, csv_path: Path, bag_path: Path, jpeg_quality: int) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.jpeg_quality = jpeg_quality
        self._file = csv_path.open("w", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(CSV_COLUMNS)
        try:
            self._bag = Writer(bag_path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
            self._bag.open()
        except Exception as exc:
            self._file.close()
            raise CamservoError(f"{bag_path}: cannot create the bag ({exc})") from exc
        image = self._bag.add_connection(IMAGE_TOPIC, IMAGE_MSGTYPE, typestore=camservo_typestore())
        self._connections = {IMAGE_TOPIC: image, **add_annotation_connections(self._bag)}

    def write(self, frame: Frame, pose: RobotPose | None) -> None:
        self._csv.writerow(csv_row(frame, pose))
        t_ns, raw = encode_frame(frame, self.jpeg_quality)
        self._bag.write(self._connections[IMAGE_TOPIC], t_ns, raw)
        self._bag.write(self._connections[ANNOTATIONS_TOPIC], t_ns, encode_annotations(pose, t_ns))
        detections = encode_detections(pose, t_ns, IMAGE_FRAME_ID)
        self._bag.write(self._connections[DETECTIONS_TOPIC], t_ns, detections)

    def __enter__(self) -> PoseWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self._bag.close()
        finally:
            self._file.close()


def csv_row(frame: Frame, pose: RobotPose | None) -> list[object]:
    head: list[object] = [frame.index, f"{frame.t_s:.9f}"]
    if pose is None:
        return [*head, 0, *[""] * (len(CSV_COLUMNS) - 3)]
    values = (pose.u_px, pose.v_px, pose.phi_rad, *pose.box.xyxy_px)
    scores = (pose.detection_score, pose.heading_confidence)
    return [*head, 1, *(f"{x:.3f}" for x in values), *(f"{x:.4f}" for x in scores)]


def figures(summary: TrackSummary) -> dict[str, object]:
    return {
        "source": summary.source,
        "frames": summary.frames,
        "found_fraction": summary.found_fraction,
        "fps": summary.fps,
        "seconds": summary.seconds,
        "dropped": summary.dropped,
        "skipped": summary.skipped,
        "live": summary.live,
        "interrupted": summary.interrupted,
        "csv": str(summary.csv_path),
        "mcap": str(summary.mcap_path),
    }


def describe(summary: TrackSummary) -> str:
    line = (
        f"tracked {summary.frames} frames in {summary.seconds:.1f} s ({summary.fps:.1f} frames/s), "
        f"robot found in {100 * summary.found_fraction:.0f} %, {summary.dropped} dropped"
    )
    if summary.skipped:
        line += f", {summary.skipped} undecodable skipped"
    if summary.interrupted:
        line += " (stopped on request)"
    return f"{line}; poses in {summary.csv_path} and {summary.mcap_path}"
