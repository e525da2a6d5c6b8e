"""Real cameras through OpenCV: a USB index, a /dev/videoN device, an RTSP or HTTP (MJPEG)
URL, a GStreamer pipeline (a string with `!` in it, read with CAP_GSTREAMER when this
OpenCV has it), or a video file.

A reader thread grabs frames as they come and keeps only the newest, stamped with the
monotonic time it arrived: a control loop that falls behind acts on the latest picture,
never on a queue of old ones, and the frames it never saw are counted as dropped. A
stream that stops is reopened with exponential backoff; `read` gives up with a one-line
error when no frame has come for give_up_s. A video file plays at its own frame rate
(or as fast as it decodes, with realtime off) and ends the source when it ends, with a
`SourceEndedError`: a StopIteration to whoever iterates the source, and a one-line error to a
step that did not expect its camera to end. Footage to be read frame by frame, none
dropped, is `camservo.io.footage`'s.
"""

from __future__ import annotations

import re
import threading
import time
from collections import deque
from pathlib import Path

import cv2
from pydantic import BaseModel, ConfigDict, Field

from camservo.errors import CamservoError
from camservo.io.base import FrameSource
from camservo.types import Frame

RATE_WINDOW_S = 2.0


class CameraConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    source: str = Field(
        description="USB index (0, 1, ...), /dev/videoN, rtsp:// or http:// URL, a GStreamer "
        "pipeline (with '!'), or a video file"
    )
    give_up_s: float = Field(10.0, gt=0, le=600, description="no frame for this long: read() fails")
    backoff_s: float = Field(0.25, gt=0, le=60, description="first wait before reconnecting")
    backoff_max_s: float = Field(4.0, gt=0, le=60, description="longest wait between tries")
    realtime_file: bool = Field(True, description="play files at their own frame rate")


V4L2_DEVICE = re.compile(r"/dev/video[0-9]+")


class SourceEndedError(CamservoError, StopIteration):
    """A camera or footage source that has no more frames (a video file that ended).

    A StopIteration, so iterating a source just stops; a CamservoError, so a step that did
    not expect its camera to end stops in one line (the robot stopped on the way out)."""


def is_gstreamer(source: str) -> bool:
    """A GStreamer pipeline, as gst-launch writes one: elements joined by `!`."""
    return "!" in source and "://" not in source.split("!")[0]


def is_live_source(source: str) -> bool:
    """A camera that delivers frames as they come, rather than a file read to its end."""
    return (
        source.isdigit()
        or "://" in source
        or V4L2_DEVICE.fullmatch(source) is not None
        or is_gstreamer(source)
    )


def has_gstreamer() -> bool:
    """Whether this OpenCV was built with GStreamer (the opencv-python wheels are not)."""
    return bool(cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER))


def check_openable(source: str) -> None:
    """A one-line CamservoError for a live source that cannot be opened at all, before
    any try: a device file that is not there, a pipeline without GStreamer."""
    if V4L2_DEVICE.fullmatch(source) and not Path(source).exists():
        raise CamservoError(f"camera {source!r}: no such video device")
    if is_gstreamer(source) and not has_gstreamer():
        raise CamservoError(
            f"camera {source!r}: this OpenCV ({cv2.__version__}) was built without GStreamer, "
            "so it cannot run a pipeline; install an OpenCV built with GStreamer, or give a "
            "device, a URL or a file"
        )


def open_capture(source: str) -> cv2.VideoCapture:
    """The OpenCV capture for a source, with the backend its kind needs (not yet checked
    for being open)."""
    if source.isdigit():
        return cv2.VideoCapture(int(source))
    if V4L2_DEVICE.fullmatch(source):
        return cv2.VideoCapture(source, cv2.CAP_V4L2)
    if is_gstreamer(source):
        return cv2.VideoCapture(source, cv2.CAP_GSTREAMER)
    if "://" in source:
        # Without these a dead network stream blocks a read for half a minute.
        timeouts = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, 5000, cv2.CAP_PROP_READ_TIMEOUT_MSEC, 2000]
        return cv2.VideoCapture(source, cv2.CAP_FFMPEG, timeouts)
    return cv2.VideoCapture(source)


class OpenCvCamera(FrameSource):
    repeats_pictures = True  # a stuck encoder or relay repeats its last picture

    def __init__(self, cfg: CameraConfig) -> None:
        self.cfg = cfg
        self.source = cfg.source
        self.is_file = not is_live_source(cfg.source)
        if self.is_file and not Path(cfg.source).is_file():
            raise CamservoError(f"video file {cfg.source!r} does not exist")
        check_openable(cfg.source)
        self.cap = self._open()
        if self.cap is None:
            what = (
                f"video file {cfg.source!r} is not a video OpenCV can read"
                if self.is_file
                else (f"camera {cfg.source!r} cannot be opened")
            )
            raise CamservoError(what)
        self.file_fps = self.cap.get(cv2.CAP_PROP_FPS) if self.is_file else 0.0
        self._cond = threading.Condition()
        self._latest: Frame | None = None
        self._unread = False
        self._ended = False
        self._stop = threading.Event()
        self._index = 0
        self.dropped = 0
        self.reconnects = 0
        self.rate_hz = 0.0
        self._arrivals: deque[float] = deque()
        self._thread = threading.Thread(target=self._reader, name="camera-reader", daemon=True)
        self._thread.start()

    def _open(self) -> cv2.VideoCapture | None:
        cap = open_capture(self.source)
        if not cap.isOpened():
            cap.release()
            return None
        if self.is_file and cap.get(cv2.CAP_PROP_FRAME_COUNT) <= 0:
            cap.release()
            return None
        return cap

    def _reader(self) -> None:
        backoff_s = self.cfg.backoff_s
        while not self._stop.is_set():
            ok, image = self.cap.read() if self.cap is not None else (False, None)
            now = time.monotonic()
            if ok and image is not None and image.ndim == 3:
                backoff_s = self.cfg.backoff_s
                self._deliver(Frame(image, now, self._index))
                self._index += 1
                if self.is_file and self.cfg.realtime_file and self.file_fps > 0:
                    time.sleep(max(0.0, 1.0 / self.file_fps - (time.monotonic() - now)))
                continue
            if self.is_file:
                with self._cond:
                    self._ended = True
                    self._cond.notify_all()
                return
            # The stream dropped: reopen with backoff until it is back or we are closed.
            if self.cap is not None:
                self.cap.release()
                self.cap = None
            if self._stop.wait(backoff_s):
                return
            backoff_s = min(self.cfg.backoff_max_s, backoff_s * 2)
            self.cap = self._open()
            if self.cap is not None:
                self.reconnects += 1

    def _deliver(self, frame: Frame) -> None:
        with self._cond:
            if self._unread:
                self.dropped += 1
            self._latest, self._unread = frame, True
            # Frames over the last RATE_WINDOW_S: network streams arrive in bursts.
            self._arrivals.append(frame.t_s)
            while self._arrivals[0] < frame.t_s - RATE_WINDOW_S:
                self._arrivals.popleft()
            span_s = self._arrivals[-1] - self._arrivals[0]
            self.rate_hz = (len(self._arrivals) - 1) / span_s if span_s > 0.5 else 0.0
            self._cond.notify_all()

    def read(self) -> Frame:
        """The newest frame not yet returned; waits for one up to give_up_s."""
        frame = self.read_within(self.cfg.give_up_s)
        if frame is None:
            raise CamservoError(
                f"camera {self.source!r}: no frame for {self.cfg.give_up_s:g} s (stream stopped)"
            )
        return frame

    def read_within(self, timeout_s: float) -> Frame | None:
        with self._cond:
            self._cond.wait_for(
                lambda: self._unread or self._ended or self._stop.is_set(), timeout=timeout_s
            )
            if self._unread and self._latest is not None:
                self._unread = False
                return self._latest
            if self._ended:
                raise SourceEndedError(
                    f"video file {self.source!r} ended after {self._index} frames"
                )
            if self._stop.is_set():
                raise StopIteration
        return None

    def close(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        if self.cap is not None:
            self.cap.release()
