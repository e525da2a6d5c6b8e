"""The GUI's HTTP server against bad and heavy requests: bounds, one-line 4xx, the stop
first whatever else runs, and only loopback Host names without a token."""

import http.client
import json
import os
import queue
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from camservo.gui.app import MAX_JSON_DEPTH, create_app, is_loopback_host_header
from gui.kit import LOCAL, SPIN, write_spin_recording

HERE = Path(__file__).parent
PYTHONPATH = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
A = {"X-Camservo-Client": "client-a"}
BOXES = {
    "first_frame": SPIN[0],
    "last_frame": SPIN[1],
    "first_box_xyxy_px": [10, 10, 30, 30],
    "last_box_xyxy_px": [40, 20, 60, 40],
}


def one_line_error(r, status):
    assert r.status_code == status, (r.status_code, r.text)
    error = r.json()["error"] if "json" in r.headers["content-type"] else r.text
    assert error and "\n" not in error and "Traceback" not in error
    return error


# --- sizes ----------------------------------------------------------------------------


@pytest.mark.parametrize("last_frame", [26, 1_500_000, 10**9])
def test_spin_boxes_only_for_the_recordings_frames(client, deployment, last_frame):
    write_spin_recording(deployment)  # 26 frames
    t0 = time.monotonic()
    r = client.post("/api/spins/boxes", json={**BOXES, "last_frame": last_frame})
    assert time.monotonic() - t0 < 1.0
    error = one_line_error(r, 422)
    assert f"last_frame {last_frame} is not in the spin recording (26 frames)" in error
    assert len(client.post("/api/spins/boxes", json={**BOXES, "last_frame": 25}).json()["linear"])


def test_a_chunked_body_is_counted_as_it_arrives(client):
    """No Content-Length: the bytes that arrive count."""

    def chunks():
        yield b'{"corners_px": [[30, 60], [130, 60]], "pad": "'
        for _ in range(32):
            yield b"x" * (64 << 10)  # 2 MiB in all
        yield b'"}'

    r = client.put("/api/path", content=chunks())
    assert "content-length" not in {k.lower() for k in r.request.headers}
    assert "over 1 MiB" in one_line_error(r, 413)
    small = client.put("/api/path", content=iter([b'{"corners_px": [[30, 60], [130, 60]]}']))
    assert small.status_code == 200, small.text


@pytest.mark.parametrize(
    ("url", "method"),
    [
        ("/api/geofence", "put"),
        ("/api/path", "put"),
        ("/api/spins/annotations", "put"),
        ("/api/spins/boxes", "post"),
        ("/api/teleop", "post"),
        ("/api/steps/follow", "post"),
    ],
)
@pytest.mark.parametrize("depth", [5000, MAX_JSON_DEPTH + 1])
def test_deeply_nested_json_is_a_400(client, deployment, url, method, depth):
    write_spin_recording(deployment)
    deep = "[" * depth + "]" * depth
    headers = {**A, "Content-Type": "application/json"}
    r = getattr(client, method)(url, content=deep, headers=headers)
    if url in ("/api/teleop", "/api/steps/follow") and depth < 1000:
        assert r.status_code == 422  # a model's body: a list is not the object it wants
    else:
        one_line_error(r, 400)


# --- headers and paths ----------------------------------------------------------------


@pytest.mark.parametrize("origin", [b"http://\xff\xfe.example", b"http://[::1", b"\xc3("])
def test_a_broken_origin_header_is_a_400(served, origin):
    url, _, robot = served
    conn = http.client.HTTPConnection(url.removeprefix("http://"), timeout=5)
    conn.putrequest("POST", "/api/teleop")
    conn.putheader("Origin", origin)
    conn.putheader("X-Camservo-Client", "a")
    conn.putheader("Content-Length", "0")
    conn.endheaders()
    r = conn.getresponse()
    assert r.status == 400 and b"Origin" in r.read()
    conn.close()
    assert robot.last() is None


@pytest.mark.parametrize(
    "path",
    [
        "/api/files/a%00.json",
        "/api/files/gui%00/x.png",
        "/static/app%00.js",
        "/api/steps/%00",
        "/api/spins/frame/1%00.jpg",
        "/%0d%0a",
    ],
)
def test_a_control_character_in_the_path_is_a_400(client, path):
    assert "control character" in one_line_error(client.get(path), 400)


def test_a_file_name_the_file_system_refuses_is_a_404(client):
    r = client.get("/api/files/" + "a" * 300 + ".json")
    assert "no such plot" in one_line_error(r, 404)


def test_a_bug_is_a_500_in_one_line(fake_session, monkeypatch):
    session = fake_session[0]

    def broken():
        raise RuntimeError("a bug\nover two lines")

    monkeypatch.setattr(session.hub, "state", broken)
    with TestClient(session.app, base_url=LOCAL, raise_server_exceptions=False) as c:
        error = one_line_error(c.get("/api/state"), 500)
    assert error == "/api/state: internal error (RuntimeError)"


def test_not_found_and_wrong_method_are_one_line(client):
    assert one_line_error(client.get("/api/nothing"), 404) == "/api/nothing: Not Found"
    r = client.get("/api/stop")
    assert one_line_error(r, 405) and r.headers["allow"] == "POST"


# --- DNS rebinding ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("", False),
        ("localhost", True),
        ("LOCALHOST:18005", True),
        ("127.0.0.1", True),
        ("127.0.0.1:18005", True),
        ("127.3.2.1:80", True),
        ("[::1]", True),
        ("[::1]:18005", True),
        ("::1", False),  # a Host header writes an IPv6 address in brackets
        ("evil.example:18005", False),
        ("localhost.evil.example", False),
        ("127.0.0.1.evil.example", False),
        ("192.168.1.20:18005", False),
        ("localhost:port", False),
        ("[::1]x", False),
    ],
)
def test_loopback_host_names(host, loopback):
    assert is_loopback_host_header(host) is loopback


def test_a_rebound_name_cannot_drive_a_loopback_gui(client, fake_session):
    robot = fake_session[2]
    evil = {**A, "Host": "evil.example:18005", "Origin": "http://evil.example:18005"}
    r = client.post("/api/teleop", json={"v_mps": 0.2, "omega_radps": 0.0}, headers=evil)
    assert "evil.example:18005" in one_line_error(r, 421)
    assert client.get("/api/state", headers={"Host": "evil.example"}).status_code == 421
    assert robot.last() is None  # nothing went out
    local = {**A, "Host": "localhost:18005", "Origin": "http://localhost:18005"}
    r = client.post("/api/teleop", json={"v_mps": 0.2, "omega_radps": 0.0}, headers=local)
    assert r.status_code == 200 and robot.last().v_mps == pytest.approx(0.2)


def test_a_gui_with_a_token_serves_any_host_name_that_carries_it(fake_session):
    session = fake_session[0]
    app = create_app(session.hub, session.runner, session.deploy, token="s3cret")
    with TestClient(app, base_url="http://robot.lan:8000") as c:
        assert c.get("/api/state").status_code == 401
        assert c.get("/api/state?token=s3cret").status_code == 200


# --- the stop first ---------------------------------------------------------------------


@pytest.mark.slow  # 40 heavy requests held for seconds; the other stop tests are fast
def test_stop_answers_at_once_while_heavy_requests_run(deployment):
    """Heavy requests fill the shared thread pool (sleeping) and the CPU (computing) of
    the GUI's process; 50 stops in a row each answer within 100 ms (p99), zero goes out.
    The page runs in a process of its own, as it does for a browser."""
    server = subprocess.Popen(
        [sys.executable, str(HERE / "heavy_server.py"), str(deployment)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parent), *PYTHONPATH])},
    )
    lines = _lines_of(server)
    try:
        host = _next_line(lines, 30, "the GUI did not start").removeprefix("http://")
        answers_s, load = _stops_under_load(host, lines, cpu=2, sleeping=48, stops=50)
        server.stdin.close()  # which ends the heavy requests
        for t in load:
            t.join(timeout=30)
        report = json.loads(_next_line(lines, 20, "the GUI did not end"))
        assert server.wait(timeout=20) == 0
    finally:
        server.kill()
        server.wait()
    p50_ms = 1000 * statistics.median(answers_s)
    p99_ms = 1000 * statistics.quantiles(answers_s, n=100, method="inclusive")[98]
    print(f"stop under load: p50 {p50_ms:.1f} ms, p99 {p99_ms:.1f} ms")
    assert p99_ms < 100, (p50_ms, p99_ms, [round(1000 * a) for a in answers_s])
    assert min(report["busy"]) >= 40, report["busy"]  # the server's pool was full all along
    assert report["last"]  # the robot's last command was zero


def _stops_under_load(host, server_lines, cpu, sleeping, stops):
    """Seconds each stop took to answer, one after another, with the heavy requests out,
    and the threads that sent those requests (they end when the server is told to end)."""

    def post_boxes(last_frame):
        conn = http.client.HTTPConnection(host, timeout=30)
        body = json.dumps({"first_frame": 5, "last_frame": last_frame})
        conn.request("POST", "/api/spins/boxes", body, {"Content-Type": "application/json"})
        conn.getresponse().read()
        conn.close()

    load = [21] * cpu + [20] * sleeping  # heavy_server.py burns the CPU for last_frame 21
    threads = [threading.Thread(target=post_boxes, args=(f,), daemon=True) for f in load]
    for t in threads:
        t.start()
    assert _next_line(server_lines, 10, "the heavy requests never ran at once") == "loaded"
    conn = http.client.HTTPConnection(host, timeout=10)
    answers_s = []
    for _ in range(stops):
        t0 = time.perf_counter()
        conn.request("POST", "/api/stop")
        r = conn.getresponse()
        assert r.status == 200 and r.read() == b'{"stopped":true}'
        answers_s.append(time.perf_counter() - t0)
        time.sleep(0.01)
    conn.close()
    return answers_s, threads


def _lines_of(proc):
    lines = queue.Queue()

    def read():
        for line in proc.stdout:
            lines.put(line.strip())

    threading.Thread(target=read, daemon=True).start()
    return lines


def _next_line(lines, timeout_s, otherwise):
    try:
        return lines.get(timeout=timeout_s)
    except queue.Empty:
        raise AssertionError(f"{otherwise} in {timeout_s} s") from None
