"""Fuzz the operator's page over HTTP, on a session with a fake camera and robot: random
JSON (or not JSON, or JSON nested thousands deep) to every POST and PUT route of the
app, random headers (Host, Origin, Content-Type, Content-Length, bytes that are not
UTF-8), random paths (percent-encoded bytes, %00, dot segments, very long), chunked
bodies around the 1 MiB limit, and raw requests on a real socket.

Bad input is a 4xx, never a 5xx or a hang. On a session without a token, a Host that
does not name loopback is refused, and so is a request from another origin; on one with
a token, a request without it is a 401: none of them moves the robot. No file outside
the deployment is served."""

from __future__ import annotations

import json
import socket
import string
import typing
from urllib.parse import quote

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from hypothesis import assume, event, given
from hypothesis import strategies as st
from pydantic import ValidationError

from camservo.config import write_json
from camservo.gui.server import ServerThread, open_session
from camservo.gui.steps import StepName, StepOptions
from camservo.spin.schema import SPINS_FILE, SpinSession
from fuzz.kit import (
    SPIN_ANNOTATIONS,
    SPIN_SESSION,
    Hang,
    Http5xxError,
    fuzz,
    json_values,
    mutated,
    write_spin_recording,
)
from gui.kit import FakeCamera, FakeRobot, StillPerception, wait_for

LOCAL = "http://127.0.0.1"
STEP_NAMES = set(typing.get_args(StepName))
CLIENT = {"X-Camservo-Client": "fuzz"}
SECRET = b'{"secret": "outside the deployment"}'
MIB = 1 << 20
VALID_BODIES = {
    "/api/teleop": {"v_mps": 0.1, "omega_radps": 0.2},
    "/api/geofence": {"polygon_px": [[20, 100], [140, 100], [120, 30], [40, 30]]},
    "/api/path": {"corners_px": [[30, 60], [130, 60], [130, 100]]},
    "/api/robots/{name}/path": {"corners_px": [[30, 60], [130, 60]]},
    "/api/spins/annotations": {"spins": SPIN_ANNOTATIONS["spins"]},
    "/api/spins/boxes": SPIN_ANNOTATIONS["spins"][0],
    "/api/steps/{name}": {"minutes": 1.0, "max_seconds": 10.0, "epochs": 1},
}


class Gui:
    """The session under test: its TestClient, the session, its robot, and the URL of
    the same app on a real port. Named by its URL in hypothesis's reports."""

    def __init__(self, client: TestClient, session, robot: FakeRobot, url: str) -> None:
        self.client, self.session, self.robot, self.url = client, session, robot, url

    def __repr__(self) -> str:
        return f"Gui({self.url})"


@pytest.fixture(scope="module")
def gui(tmp_path_factory):
    root = tmp_path_factory.mktemp("gui")
    (root / "secret.json").write_bytes(SECRET)
    deployment = root / "deploy"
    deployment.mkdir()
    (deployment / "deployment.yaml").write_text(
        "gui: {deadman_s: 0.3, control_idle_s: 30}\nsafety: {stall_box_widths: 0}\n"
    )
    recording = deployment / "spin" / "recording"
    write_spin_recording(recording)
    write_json(SpinSession.model_validate(SPIN_SESSION), recording / SPINS_FILE)
    camera, robot = FakeCamera(), FakeRobot()
    session = open_session(
        deployment, devices=(camera, robot), perception=lambda d: StillPerception()
    )
    server = None
    try:
        assert wait_for(lambda: session.hub.image_wh is not None, 10.0)
        server = ServerThread(session.app)
        with TestClient(session.app, base_url=LOCAL, raise_server_exceptions=False) as client:
            yield Gui(client, session, robot, server.url)
    finally:
        if server is not None:
            server.close()
        session.close()


def answered(response):
    """The response, unless it is a 5xx."""
    if response.status_code >= 500:
        raise Http5xxError(
            f"{response.request.method} {response.request.url.raw_path[:200]!r} answered "
            f"{response.status_code}: {response.text[:300]}"
        )
    event(f"{response.status_code // 100}xx")
    return response


def _routes(app):
    return sorted(
        (route.path, method)
        for route in app.routes
        if isinstance(route, APIRoute)
        for method in route.methods
        if method in ("POST", "PUT")
    )


def nested(depth: int, kind: str) -> bytes:
    if kind == "list":
        return b"[" * depth + b"]" * depth
    return b'{"a":' * depth + b"1" + b"}" * depth


def bodies(template: str):
    """What a POST or PUT may carry: the route's body changed, any JSON, JSON nested
    deep, bytes that are not JSON or not UTF-8, or nothing."""
    valid = VALID_BODIES.get(template, {})
    dump = lambda d: json.dumps(d).encode()  # noqa: E731
    return st.one_of(
        mutated(valid, max_changes=2).map(dump),
        json_values.map(dump),
        st.builds(nested, st.integers(1, 100_000), st.sampled_from(["list", "dict"])),
        st.binary(max_size=64),
        st.sampled_from([b"", b"null", b"NaN", b'{"v_mps": 1e999}', b"\xff\xfe{}", b"{" * 3]),
    )


def path_value(name: str):
    if name == "name":  # a step's or a robot's
        return st.sampled_from([*sorted(STEP_NAMES), "robot1"]) | st.text(max_size=12)
    if name == "button":
        return st.sampled_from(["placed", "spin_done"]) | st.text(max_size=12)
    return st.text(max_size=12)


def would_start_a_step(template: str, name: str, body: bytes) -> bool:
    """Whether a request would start a step (a spin or a training) on the fake devices."""
    if template != "/api/steps/{name}" or name not in STEP_NAMES:
        return False
    if not body.strip():
        return True
    try:
        StepOptions.model_validate_json(body)
    except (ValidationError, ValueError):
        return False
    return True


@pytest.mark.parametrize("frame", [[], {}, [2]])
def test_spin_frames_that_are_lists_or_objects_are_a_422(gui, frame):
    spin = {**SPIN_ANNOTATIONS["spins"][0], "first_frame": frame}
    r = gui.client.put("/api/spins/annotations", json={"spins": [spin]}, headers=CLIENT)
    assert r.status_code == 422, (r.status_code, r.text)


@fuzz(300)
@given(data=st.data())
def test_every_post_and_put_route_answers_any_body_with_no_5xx(gui, data):
    client = gui.client
    template, method = data.draw(st.sampled_from(_routes(gui.session.app)), label="route")
    params = {
        part[1:-1].split(":")[0]: data.draw(path_value(part[1:-1].split(":")[0]), label=part)
        for part in template.split("/")
        if part.startswith("{")
    }
    body = data.draw(bodies(template), label="body")
    assume(not would_start_a_step(template, params.get("name", ""), body))
    content_type = data.draw(
        st.sampled_from(["application/json", "text/plain", "application/x-www-form-urlencoded"])
        | st.text(max_size=20),
        label="content type",
    )
    url = template
    for name, value in params.items():
        url = url.replace(f"{{{name}}}", quote(value, safe="") or "%20")
    headers = {**CLIENT, "Content-Type": content_type.encode("utf-8")}
    answered(client.request(method, url, content=body, headers=headers))
    client.post("/api/stop")  # whatever a teleop did: the next case starts stopped


# --- headers -----------------------------------------------------------------------------

LOOPBACK_HOSTS = ["127.0.0.1", "localhost", "LocalHost:8000", "127.0.0.1:80", "[::1]", "[::1]:1"]
FOREIGN_HOSTS = [
    "evil.example",
    "evil.example:8000",
    "localhost.evil.example",
    "127.0.0.1.evil.example",
    "10.0.0.7:8000",
    "0.0.0.0",
    "[::]",
    "localhost:port",
    "",
]
header_bytes = st.binary(max_size=24).filter(lambda b: b"\r" not in b and b"\n" not in b)
header_text = st.text(st.characters(codec="latin-1", exclude_characters="\r\n"), max_size=24)


@st.composite
def hosts(draw):
    """(a Host header, whether it names loopback)."""
    if draw(st.booleans()):
        return draw(st.sampled_from(LOOPBACK_HOSTS)).encode(), True
    foreign = st.sampled_from(FOREIGN_HOSTS).map(str.encode) | header_bytes.map(
        lambda b: b"\xff" + b  # not ASCII: never a loopback name
    )
    return draw(foreign), False


@fuzz(150)
@given(
    host=hosts(),
    origin=st.none() | st.sampled_from(["same", "http://evil.example"]) | header_bytes,
    others=st.dictionaries(
        st.sampled_from(
            ["Content-Type", "Content-Length", "Cookie", "Authorization", "X-Camservo-Client"]
        ),
        header_bytes | header_text.map(str.encode),
        max_size=3,
    ),
    route=st.sampled_from(
        [("GET", "/api/state"), ("POST", "/api/teleop"), ("PUT", "/api/path"), ("GET", "/")]
    ),
)
def test_headers_never_give_a_5xx_and_only_a_loopback_host_of_this_origin_drives(
    gui, host, origin, others, route
):
    client, robot = gui.client, gui.robot
    (host_value, loopback), (method, url) = host, route
    headers = {"Host": host_value, **CLIENT, **others}
    if origin == "same":
        headers["Origin"] = b"http://" + host_value
    elif origin is not None:
        headers["Origin"] = origin if isinstance(origin, bytes) else origin.encode()
    same_origin = origin in (None, "same")
    body = json.dumps(VALID_BODIES.get(url, {})).encode()
    if "Content-Length" in headers:  # httpx would send its own as well
        headers["Content-Length"] = headers["Content-Length"] or b"0"
        body = b"" if method == "GET" else body
    sent_before = len(robot.sent)
    response = answered(client.request(method, url, content=body, headers=headers))
    moved = any(not t.is_zero for _, t in robot.sent[sent_before:])
    client.post("/api/stop")
    if not loopback:
        assert response.status_code in (400, 421), (host_value, response.status_code)
    if not (loopback and same_origin):
        assert 400 <= response.status_code < 500 and not moved, (headers, response.text)


# --- paths ---------------------------------------------------------------------------------

PREFIXES = ["/", "/api/files/", "/static/", "/api/spins/frame/", "/api/steps/", "/api/"]
escaped = st.integers(0, 255).map(lambda b: f"%{b:02X}")
segment = st.lists(
    st.sampled_from(["..", ".", "%2e%2e", "%2E", "%00", "%2F", "~", "a.json", "b.png", ""])
    | escaped
    | st.text(string.ascii_letters + string.digits + "-_.", min_size=1, max_size=8)
    | st.text(max_size=4),
    min_size=1,
    max_size=6,
).map("".join)


@fuzz(150)
@given(
    prefix=st.sampled_from(PREFIXES),
    segments=st.lists(segment, max_size=5),
    long=st.sampled_from([0, 0, 0, 300, 5000]),
    method=st.sampled_from(["GET", "GET", "HEAD", "POST"]),
)
def test_any_path_is_answered_without_a_5xx_and_nothing_outside_is_served(
    gui, prefix, segments, long, method
):
    client = gui.client
    # Escaped as a browser would (httpx sends no raw control characters); "%" is kept, so
    # the segments' own escapes (%00, %2e%2e, %2F) reach the server as they are.
    url = quote(prefix + "/".join(segments), safe="/%.~-_") + "a" * long
    response = answered(client.request(method, url, headers=CLIENT))
    assert SECRET not in response.content


# --- bodies around the limit, chunked --------------------------------------------------------


@fuzz(12)
@given(
    size=st.sampled_from([MIB - 100, MIB + 1, 2 * MIB, 3 * MIB + 17]),
    chunk=st.sampled_from([1 << 10, 64 << 10, 1 << 20]),
    url=st.sampled_from(["/api/path", "/api/geofence", "/api/spins/boxes", "/api/teleop"]),
)
def test_a_chunked_body_over_1_mib_is_a_413_and_one_under_is_read(gui, size, chunk, url):
    client = gui.client
    head = b'{"corners_px": [[30, 60], [130, 60]], "pad": "'
    filler = size - len(head) - 2

    def chunks():
        yield head
        for start in range(0, filler, chunk):
            yield b"x" * min(chunk, filler - start)
        yield b'"}'

    method = "PUT" if url in ("/api/path", "/api/geofence") else "POST"
    response = answered(client.request(method, url, content=chunks(), headers=CLIENT))
    if size > MIB:
        assert response.status_code == 413, response.text[:200]
    else:
        assert response.status_code != 413, response.text[:200]


# --- raw requests on a socket ----------------------------------------------------------------

METHODS = [b"GET", b"POST", b"PUT", b"OPTIONS", b"DELETE", b"BREW", b"G\xffT"]


@st.composite
def raw_requests(draw):
    method = draw(st.sampled_from(METHODS))
    target = draw(
        st.sampled_from([b"/api/state", b"/api/files/a%00.json", b"/static/%ff%fe", b"*"])
        | st.binary(min_size=1, max_size=40)
        .filter(lambda b: not any(c in b for c in b" \r\n"))
        .map(lambda b: b"/" + b)
    )
    host = draw(st.sampled_from([b"127.0.0.1", b"localhost:1", b"evil.example", b"\xff\xfe"]))
    lines = [method + b" " + target + b" HTTP/1.1", b"Host: " + host]
    for _ in range(draw(st.integers(0, 3))):
        name = draw(st.sampled_from([b"Origin", b"Content-Type", b"X-Camservo-Client", b"X-\xff"]))
        lines.append(name + b": " + draw(header_bytes))
    body = draw(st.sampled_from([b"", b'{"v_mps": 0.1, "omega_radps": 0}', b"\xff" * 10]))
    framing = draw(st.sampled_from(["length", "chunked", "bad chunked", "none"]))
    if framing == "length":
        lines.append(b"Content-Length: %d" % len(body))
    elif framing in ("chunked", "bad chunked"):
        lines.append(b"Transfer-Encoding: chunked")
        size = b"%x" % len(body) if framing == "chunked" else b"zz"
        body = size + b"\r\n" + body + b"\r\n0\r\n\r\n"
    lines.append(b"Connection: close")
    return b"\r\n".join(lines) + b"\r\n\r\n" + body


def status_of(url: str, request: bytes, timeout_s: float = 5.0) -> int | None:
    """The status a real server answers a raw request with; None when it closes without
    an answer (what uvicorn does with some requests it cannot parse)."""
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=timeout_s) as conn:
        conn.sendall(request)
        reply = b""
        while b"\r\n" not in reply:
            try:
                got = conn.recv(4096)
            except ConnectionResetError:
                return None
            except TimeoutError:
                raise Hang(f"no answer within {timeout_s:g} s to {request[:300]!r}") from None
            if not got:
                return None
            reply += got
    return int(reply.split(b" ", 2)[1])


@fuzz(150)
@given(request=raw_requests())
def test_a_raw_request_on_the_socket_is_never_a_5xx(gui, request):
    status = status_of(gui.url, request)
    event(f"{status // 100}xx" if status is not None else "closed")
    if status is not None and status >= 500:
        raise Http5xxError(f"{request[:300]!r} answered {status}")


# --- a session with a token -------------------------------------------------------------------

TOKEN = "s3cret-token"


@pytest.fixture(scope="module")
def with_token(gui):
    """The same session served by an app that asks for a token, on any Host."""
    from camservo.gui.app import create_app

    s = gui.session
    app = create_app(s.hub, s.runner, s.deploy, token=TOKEN)
    base = "http://robot.lan:8000"
    with TestClient(app, base_url=base, raise_server_exceptions=False) as client:
        yield client


credential = st.one_of(
    st.just(TOKEN),
    st.sampled_from(["", TOKEN[:-1], TOKEN + "x", TOKEN.upper(), " " + TOKEN]),
    header_text,
)


@fuzz(100)
@given(
    bearer=st.none() | credential,
    cookie=st.none() | credential,
    query=st.none() | credential,
    raw=st.none() | header_bytes,
    route=st.sampled_from([("GET", "/api/state"), ("POST", "/api/teleop"), ("GET", "/")]),
)
def test_without_its_token_a_token_session_answers_401_and_nothing_moves(
    gui, with_token, bearer, cookie, query, raw, route
):
    method, url = route
    headers = dict(CLIENT)
    if bearer is not None:
        headers["Authorization"] = ("Bearer " + bearer).encode("utf-8")
    if cookie is not None:
        headers["Cookie"] = ("camservo_token=" + cookie).encode("utf-8")
    if raw is not None:
        headers["Authorization"] = raw
    params = {"token": query} if query is not None else None
    body = json.dumps(VALID_BODIES.get(url, {})).encode()
    sent_before = len(gui.robot.sent)
    with_token.cookies.clear()  # the page's cookie from an earlier case is not this one's
    response = answered(
        with_token.request(method, url, content=body, headers=headers, params=params)
    )
    moved = any(not t.is_zero for _, t in gui.robot.sent[sent_before:])
    with_token.post("/api/stop", headers={"Authorization": f"Bearer {TOKEN}"})
    given_ = {bearer if raw is None else None, cookie, query}
    if TOKEN not in given_:
        assert response.status_code == 401 and not moved, (headers, params, response.text)
