"""The camera between the simulator and the page: sim serve's MJPEG stream passed on, with
the faults an IP camera has.

- cut: every connection is closed and each new one is closed as soon as it is accepted,
  as a camera that crashed or lost power; restore() serves again.
- freeze: the connection stays and parts keep coming at the camera's rate, each the
  same JPEG bytes as the last one before the freeze, as a camera whose sensor or encoder
  hung; OpenCV stamps each with its arrival time, so they look fresh.

`delivered_s` holds the monotonic time of every part written to a client: when the page
could have had a frame.
"""

from __future__ import annotations

import threading
import time
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import BinaryIO, Literal

BOUNDARY = "camservoframe"
STREAM_PATH = "/stream.mjpg"
Mode = Literal["pass", "freeze", "cut"]


def read_part(stream: BinaryIO) -> bytes | None:
    """The next JPEG of a multipart MJPEG stream (parts with a Content-Length), or None
    at its end."""
    length = None
    while True:
        line = stream.readline()
        if not line:
            return None
        text = line.strip().lower()
        if text.startswith(b"content-length:"):
            length = int(text.split(b":", 1)[1])
        elif not text and length is not None:
            data = stream.read(length)
            return data if len(data) == length else None


def part_bytes(jpeg: bytes) -> bytes:
    head = f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n\r\n"
    return head.encode() + jpeg + b"\r\n"


class MjpegRelay:
    def __init__(self, upstream_url: str, host: str = "127.0.0.1", port: int = 0) -> None:
        self.upstream_url = upstream_url
        self.mode: Mode = "pass"
        self.cond = threading.Condition()
        self.jpeg: bytes | None = None
        self.frozen: bytes | None = None
        self.seq = 0
        self.generation = 0  # a cut ends the connections of earlier generations
        self.delivered_s: list[float] = []
        self.upstream_errors = 0
        self.closed = threading.Event()
        self.httpd = ThreadingHTTPServer((host, port), self._handler())
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self.url = f"http://{host}:{self.port}{STREAM_PATH}"
        self._threads = [
            threading.Thread(target=self.httpd.serve_forever, name="relay-http", daemon=True),
            threading.Thread(target=self._pull, name="relay-upstream", daemon=True),
        ]
        for t in self._threads:
            t.start()

    def set_mode(self, mode: Mode) -> None:
        with self.cond:
            if mode == "freeze":
                self.frozen = self.jpeg
            if mode == "cut":
                self.generation += 1
            self.mode = mode
            self.cond.notify_all()

    def _pull(self) -> None:
        """Read the simulator's stream for as long as the relay runs, reconnecting."""
        while not self.closed.is_set():
            try:
                with urllib.request.urlopen(self.upstream_url, timeout=5.0) as stream:
                    while not self.closed.is_set():
                        jpeg = read_part(stream)
                        if jpeg is None:
                            break
                        self._publish(jpeg)
            except OSError:
                self.upstream_errors += 1
            self.closed.wait(0.2)

    def _publish(self, jpeg: bytes) -> None:
        with self.cond:
            self.jpeg = jpeg
            self.seq += 1
            self.cond.notify_all()

    def _next_part(self, seq: int, generation: int) -> tuple[int, bytes | None, bool]:
        """(seq, the part to send or None, whether the connection must end)."""
        with self.cond:
            self.cond.wait_for(
                lambda: self.seq > seq or self.generation != generation or self.closed.is_set(),
                timeout=1.0,
            )
            if self.closed.is_set() or self.generation != generation or self.mode == "cut":
                return seq, None, True
            if self.seq <= seq or self.jpeg is None:
                return seq, None, False
            jpeg = self.frozen if self.mode == "freeze" and self.frozen else self.jpeg
            return self.seq, jpeg, False

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        relay = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:
                pass

            def do_GET(self) -> None:
                if relay.mode == "cut":
                    self.close_connection = True
                    return  # closed unanswered: the camera is down
                if self.path.split("?")[0] != STREAM_PATH:
                    self.send_error(404)
                    return
                self.send_response(200)
                self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
                self.end_headers()
                seq, generation = 0, relay.generation
                try:
                    while True:
                        seq, jpeg, end = relay._next_part(seq, generation)
                        if end:
                            return
                        if jpeg is not None:
                            self.wfile.write(part_bytes(jpeg))
                            relay.delivered_s.append(time.monotonic())
                except (BrokenPipeError, ConnectionResetError):
                    return

        return Handler

    def close(self) -> None:
        self.closed.set()
        with self.cond:
            self.cond.notify_all()
        self.httpd.shutdown()
        self.httpd.server_close()
