"""Real cameras through OpenCV: a USB index, an RTSP or HTTP (MJPEG) URL, or a video file.

A reader thread grabs frames as they come and keeps only the newest, stamped with the
monotonic time it arrived: a control loop that falls behind acts on the latest picture,
never on a queue of old ones, and the frames it never saw are counted as dropped. A
stream that stops is reopened with exponential backoff; `read` gives up with a one-line
error when no frame has come for give_up_s. A video file plays at its own frame rate
(or as fast as it decodes, with realtime off) and ends the source when it ends.
"""

from __future__ import annotations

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
    source: str = Field(description="USB index (0, 1, ...), rtsp:// or http:// URL, or a file")
    give_up_s: float = Field(10.0, gt=0, le=600, description="no frame for this long: read() fails")
    backoff_s: float = Field(0.25, gt=0, le=60, description="first wait before reconnecting")
    backoff_max_s: float = Field(4.0, gt=0, le=60, description="longest wait between tries")
    realtime_file: bool = Field(True, description="play files at their own frame rate")


def _is_stream(source: str) -> bool:
    return source.isdigit() or "://" in source


class OpenCvCamera(FrameSource):
    repeats_pictures = True  # a stuck encoder or relay repeats its last picture

    def __init__(self, cfg: CameraConfig) -> None:
        self.cfg = cfg
        self.source = cfg.source
        self.is_file = not _is_stream(cfg.source)
        if self.is_file and not Path(cfg.source).is_file():
            raise CamservoError(f"video file {cfg.source!r} does not exist")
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
        if self.source.isdigit():
            cap = cv2.VideoCapture(int(self.source))
        elif "://" in self.source:
            # Without these a dead network stream blocks a read for half a minute.
            timeouts = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, 5000, cv2.CAP_PROP_READ_TIMEOUT_MSEC, 2000]
            cap = cv2.VideoCapture(self.source, cv2.CAP_FFMPEG, timeouts)
        else:
            cap = cv2.VideoCapture(self.source)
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
            if self._ended or self._stop.is_set():
                raise StopIteration
        return None

    def close(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        if self.cap is not None:
            self.cap.release()
