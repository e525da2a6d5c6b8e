"""The operator's page as the soak drives it (its HTTP API), and the flood of heavy requests
that STOP must cut through.

The flood's requests are the page's heaviest: the interpolated boxes of the spin
recording's longest spin (`POST /api/spins/boxes`), the current frame
(`/api/frame.jpg`), a second or so of the live view (`/api/stream.mjpg`), and bodies just
under the 1 MiB limit (`PUT /api/path`, `PUT /api/geofence`, refused after parsing).
"""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections.abc import Callable

import httpx

CLIENT = {"X-Camservo-Client": "reliability"}
FLOOD_KINDS = ("boxes", "frame", "stream", "big_path", "big_fence")


class GuiClient:
    def __init__(self, url: str) -> None:
        self.url = url
        self.http = httpx.Client(base_url=url, headers=CLIENT, timeout=30.0)

    def state(self) -> dict:
        return self.http.get("/api/state").raise_for_status().json()

    def step(self) -> dict | None:
        """The running or last step, as /api/steps gives it."""
        return self.http.get("/api/steps").raise_for_status().json()["current"]

    def wait_ready(self, timeout_s: float, alive: Callable[[], bool]) -> dict:
        """The page's state once it knows the picture's size (its camera delivers);
        RuntimeError as soon as alive() says its process has ended."""
        deadline = time.monotonic() + timeout_s
        while True:
            if not alive():
                raise RuntimeError(f"the page at {self.url} ended: see its log")
            try:
                state = self.state()
                if state["image_wh"]:
                    return state
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page at {self.url} had no camera frame in {timeout_s} s")
            time.sleep(0.2)

    def put_path(self, corners_px: list, robot_size_px: float) -> None:
        body = {"corners_px": [list(c) for c in corners_px], "robot_size_px": robot_size_px}
        self.http.put("/api/path", json=body).raise_for_status()

    def start_follow(self, max_seconds: float) -> dict:
        r = self.http.post("/api/steps/follow", json={"max_seconds": max_seconds})
        return r.raise_for_status().json()

    def stop(self, timeout_s: float = 30.0) -> tuple[float, float, int]:
        """POST /api/stop: (sent at, answered at, status); status 0 when it timed out."""
        t0 = time.monotonic()
        try:
            status = self.http.post("/api/stop", timeout=timeout_s).status_code
        except httpx.TimeoutException:
            status = 0
        return t0, time.monotonic(), status

    def close(self) -> None:
        self.http.close()


def longest_spin(http: httpx.Client) -> tuple[int, int] | None:
    """The first and last frame of the spin recording's longest spin, if there is one."""
    r = http.get("/api/spins")
    spins = r.json().get("spins", []) if r.status_code == 200 else []
    if not spins:
        return None
    s = max(spins, key=lambda s: s["last_frame"] - s["first_frame"])
    return s["first_frame"], s["last_frame"]


def _heavy(http: httpx.Client, kind: str, image_wh: tuple[int, int], spin: tuple[int, int]) -> int:
    w, h = image_wh
    if kind == "boxes":
        box = [1.0, 1.0, w / 4, h / 4]
        body = {"first_frame": spin[0], "last_frame": spin[1], "first_box_xyxy_px": box}
        return http.post("/api/spins/boxes", json={**body, "last_box_xyxy_px": box}).status_code
    if kind == "frame":
        return http.get("/api/frame.jpg").status_code
    if kind == "stream":
        with http.stream("GET", "/api/stream.mjpg") as r:
            end = time.monotonic() + 1.0
            for _ in r.iter_bytes():
                if time.monotonic() > end:
                    break
            return r.status_code
    key = "corners_px" if kind == "big_path" else "polygon_px"
    pad = "x" * ((1 << 20) - 4096)  # under the 1 MiB limit: parsed, then refused
    body = json.dumps({key: [[1, 1], [2, 2]], "pad": pad})
    where = "/api/path" if kind == "big_path" else "/api/geofence"
    headers = {"Content-Type": "application/json"}
    return http.put(where, content=body, headers=headers).status_code


class Flood:
    """`workers` threads sending heavy requests back to back until stopped. The boxes
    asked for are those of the recording's longest spin, or of spin_frames frames when
    the page has no spin recording."""

    def __init__(self, url: str, image_wh: tuple[int, int], workers: int, spin_frames: int) -> None:
        self.url, self.image_wh = url, image_wh
        with httpx.Client(base_url=url, headers=CLIENT, timeout=30.0) as http:
            self.spin = longest_spin(http) or (0, spin_frames)
        self.stop_event = threading.Event()
        self.lock = threading.Lock()
        self.statuses: dict[str, dict[str, int]] = {k: {} for k in FLOOD_KINDS}
        self.threads = [
            threading.Thread(target=self._work, args=(k,), name=f"flood-{k}", daemon=True)
            for k in range(workers)
        ]

    def _work(self, k: int) -> None:
        kinds = itertools.cycle(FLOOD_KINDS[k % len(FLOOD_KINDS) :] + FLOOD_KINDS)
        with httpx.Client(base_url=self.url, headers=CLIENT, timeout=60.0) as http:
            for kind in kinds:
                if self.stop_event.is_set():
                    return
                try:
                    status = str(_heavy(http, kind, self.image_wh, self.spin))
                except httpx.HTTPError as err:
                    status = type(err).__name__
                with self.lock:
                    counts = self.statuses[kind]
                    counts[status] = counts.get(status, 0) + 1

    def __enter__(self) -> Flood:
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_event.set()
        for t in self.threads:
            t.join(timeout=90.0)
