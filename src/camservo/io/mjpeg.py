"""An HTTP MJPEG stream server, as an IP camera serves one: multipart/x-mixed-replace.

Every client gets the newest frame when it is ready for one; a slow client skips frames
instead of queueing them. Binds 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np

from camservo.io.recording_format import encode_jpeg

BOUNDARY = "camservoframe"
STREAM_PATH = "/stream.mjpg"


class _Latest:
    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.jpeg: bytes | None = None
        self.seq = 0
        self.closed = False

    def put(self, jpeg: bytes) -> None:
        with self.cond:
            self.jpeg, self.seq = jpeg, self.seq + 1
            self.cond.notify_all()

    def wait_newer(self, seq: int, timeout_s: float) -> tuple[int, bytes | None]:
        with self.cond:
            self.cond.wait_for(lambda: self.seq > seq or self.closed, timeout=timeout_s)
            return self.seq, self.jpeg if self.seq > seq else None


class MjpegServer:
    def __init__(self, host: str = "127.0.0.1", port: int = 0, jpeg_quality: int = 85) -> None:
        latest = self.latest = _Latest()
        self.jpeg_quality = jpeg_quality

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:  # quiet: no line per request
                pass

            def do_GET(self) -> None:
                if self.path.split("?")[0] != STREAM_PATH:
                    self.send_error(404, f"the stream is at {STREAM_PATH}")
                    return
                self.send_response(200)
                self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
                self.send_header("Cache-Control", "no-cache")
                self.end_headers()
                seq = 0
                try:
                    while not latest.closed:
                        seq, jpeg = latest.wait_newer(seq, timeout_s=1.0)
                        if jpeg is None:
                            continue
                        self.wfile.write(
                            f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                            f"Content-Length: {len(jpeg)}\r\n\r\n".encode()
                            + jpeg
                            + b"\r\n"
                        )
                except (BrokenPipeError, ConnectionResetError):
                    return

        self.httpd = ThreadingHTTPServer((host, port), Handler)
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self.url = f"http://{host}:{self.port}{STREAM_PATH}"
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="mjpeg", daemon=True)
        self._thread.start()

    def publish_jpeg(self, jpeg: bytes) -> None:
        self.latest.put(jpeg)

    def publish(self, image_bgr: np.ndarray) -> None:
        self.latest.put(encode_jpeg(image_bgr, self.jpeg_quality).tobytes())

    def close(self) -> None:
        with self.latest.cond:
            self.latest.closed = True
            self.latest.cond.notify_all()
        self.httpd.shutdown()
        self.httpd.server_close()
