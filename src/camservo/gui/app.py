"""The HTTP API and the page: FastAPI over one Hub and one StepRunner.

Every request must carry the session's token when it has one (header
`Authorization: Bearer TOKEN`, `?token=TOKEN`, or the cookie the page gets when opened
with `?token=`); without it, 401. A session without a token serves loopback only, and
answers only requests whose Host names loopback (421 otherwise): a web page whose name
an attacker re-points at 127.0.0.1 (DNS rebinding) is not this page. Requests that move
the robot name their client (`X-Camservo-Client`) and are refused with 409 while another
client holds control. The stop is never refused to anyone who may use the page, and it
never waits behind other requests: it has a thread of its own.

Bad input is a 4xx with one line; the event loop only reads requests and hands work to
threads, so no request holds up another.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import secrets
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Annotated, Literal
from urllib.parse import parse_qs, urlsplit

import anyio
from fastapi import Depends, FastAPI, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import (
    FileResponse,
    JSONResponse,
    PlainTextResponse,
    Response,
    StreamingResponse,
)
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException

from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.gui.drawn import DrawnError, SpinFrames, load_drawn, save_geofence, save_path
from camservo.gui.hub import ConflictError, Hub
from camservo.gui.robots import robot_listing
from camservo.gui.steps import StepName, StepOptions, StepRunner
from camservo.io.devices import RobotEntry

STATIC = Path(__file__).parent / "static"
COOKIE = "camservo_token"
CLIENT_HEADER = "x-camservo-client"
MAX_BODY_BYTES = 1 << 20
MAX_JSON_DEPTH = 32  # the page's bodies are 4 deep at most
BOUNDARY = "camservoframe"


class TeleopIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    v_mps: float = Field(allow_inf_nan=False)
    omega_radps: float = Field(allow_inf_nan=False)


class BodyTooLarge(HTTPException):
    def __init__(self) -> None:
        super().__init__(413, "request body over 1 MiB")


def is_loopback(host: str) -> bool:
    """Whether an address (a name or an IP, no port) is this machine's loopback."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def is_loopback_host_header(host: str) -> bool:
    """Whether a Host header names loopback: localhost, 127.x.x.x or [::1], any port (an
    SSH tunnel may forward another local port to this one)."""
    if host.startswith("["):
        name, _, port = host[1:].partition("]")
        if port and not port.startswith(":"):
            return False
        port = port[1:]
    else:
        name, _, port = host.partition(":")
    return (not port or port.isdigit()) and is_loopback(name)


def _plain(status: int, message: str, **headers: str) -> Response:
    return PlainTextResponse(f"{status}: {message}", status_code=status, headers=headers)


class TokenGate:
    """ASGI middleware: the token rule, the Host and same-origin rules, the body limit.

    The same-origin rule keeps other web sites open in the operator's browser from
    driving the robot through it (a page on another origin may send requests to
    127.0.0.1 but not read or forge this one's Origin). The body limit counts the bytes
    that arrive, whatever Content-Length says (a chunked body has none).
    """

    def __init__(self, app, token: str | None) -> None:
        self.app, self.token = app, token

    def _authorised(self, scope, headers: dict[bytes, bytes]) -> bool:
        if self.token is None:
            return True
        given: list[str] = []
        auth = headers.get(b"authorization", b"").decode("latin-1")
        if auth.lower().startswith("bearer "):
            given.append(auth[7:].strip())
        given += parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
        for part in headers.get(b"cookie", b"").decode("latin-1").split(";"):
            name, _, value = part.strip().partition("=")
            if name == COOKIE:
                given.append(value)
        return any(secrets.compare_digest(g.encode(), self.token.encode()) for g in given)

    def _refusal(self, scope, headers: dict[bytes, bytes]) -> Response | None:
        if any(ord(c) < 32 or ord(c) == 127 for c in scope["path"]):
            return _plain(400, "the path holds a control character")
        if not self._authorised(scope, headers):
            return _plain(
                401,
                "this camservo GUI needs its token (open it with ?token=TOKEN, or send "
                "Authorization: Bearer TOKEN)",
                **{"WWW-Authenticate": "Bearer"},
            )
        host = headers.get(b"host", b"").decode("latin-1")
        if self.token is None and not is_loopback_host_header(host):
            return _plain(
                421,
                f"Host {host!r} is not loopback: without a token this GUI answers only "
                "localhost, 127.0.0.1 or [::1]",
            )
        if b"origin" in headers:
            try:
                origin = urlsplit(headers[b"origin"].decode("ascii")).netloc
            except (UnicodeDecodeError, ValueError):
                return _plain(400, "the Origin header is not an ASCII URL")
            if origin != host:
                return _plain(403, "requests from another origin")
        length = headers.get(b"content-length", b"0").strip() or b"0"
        if not length.isdigit():
            return _plain(400, "the Content-Length header is not a number")
        if int(length) > MAX_BODY_BYTES:
            return _plain(413, "request body over 1 MiB")
        return None

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refusal = self._refusal(scope, {k.lower(): v for k, v in scope["headers"]})
        if refusal is not None:
            await refusal(scope, receive, send)
            return
        received_bytes = 0

        async def counted():
            nonlocal received_bytes
            message = await receive()
            if message["type"] == "http.request":
                received_bytes += len(message.get("body", b""))
                if received_bytes > MAX_BODY_BYTES:
                    raise BodyTooLarge()
            return message

        await self.app(scope, counted, send)


def _error(status: int, message: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=headers)


def _depth_at_most(data: object, limit: int) -> bool:
    stack = [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict):
            children = list(node.values())
        elif isinstance(node, list):
            children = node
        else:
            continue
        if depth > limit:
            return False
        stack.extend((child, depth + 1) for child in children)
    return True


def parse_json(raw: bytes, what: str) -> object:
    """A request body as JSON: DrawnError (422) when it is not JSON, CamservoError (400)
    when nested deeper than MAX_JSON_DEPTH."""
    too_deep = f"{what}: the body is JSON nested over {MAX_JSON_DEPTH} deep"
    try:
        data = json.loads(raw)
    except RecursionError as err:
        raise CamservoError(too_deep) from err
    except (ValueError, UnicodeDecodeError) as err:
        raise DrawnError(f"{what}: the body is not valid JSON") from err
    if not _depth_at_most(data, MAX_JSON_DEPTH):
        raise CamservoError(too_deep)
    return data


async def json_body(request: Request) -> object:
    """The one body parser: the bytes arrive on the event loop, the parsing on a thread."""
    return await run_in_threadpool(parse_json, await request.body(), request.url.path)


JsonBody = Annotated[object, Depends(json_body)]


def _handle_errors(app: FastAPI) -> None:
    """Every error is one line: 4xx for what the request got wrong, 500 for a bug."""

    @app.exception_handler(ConflictError)
    async def _conflict(request: Request, err: ConflictError) -> JSONResponse:
        return _error(409, str(err))

    @app.exception_handler(DrawnError)
    async def _drawn(request: Request, err: DrawnError) -> JSONResponse:
        return _error(422, str(err))

    @app.exception_handler(CamservoError)
    async def _camservo(request: Request, err: CamservoError) -> JSONResponse:
        return _error(400, str(err))

    @app.exception_handler(HTTPException)
    async def _http(request: Request, err: HTTPException) -> JSONResponse:
        return _error(err.status_code, f"{request.url.path}: {err.detail}", err.headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, err: RequestValidationError) -> JSONResponse:
        parts = []
        for e in err.errors():
            where = ".".join(str(x) for x in e["loc"] if x != "body") or "body"
            parts.append(f"{where}: {e['msg']}")
        return _error(422, f"{request.url.path}: {'; '.join(parts)}")

    @app.exception_handler(Exception)
    async def _bug(request: Request, err: Exception) -> JSONResponse:
        # The server's log has the traceback; the page gets one line.
        return _error(500, f"{request.url.path}: internal error ({type(err).__name__})")


def create_app(
    hub: Hub,
    runner: StepRunner,
    deploy: Deployment,
    token: str | None,
    robots: list[RobotEntry] | None = None,
) -> FastAPI:
    """The GUI's app; token None: no token asked (loopback only, see server.py).
    robots: what the deployment says of each robot (model, key)."""
    app = FastAPI(title="camservo", docs_url=None, redoc_url=None, openapi_url=None)
    app.add_middleware(TokenGate, token=token)
    _handle_errors(app)
    spins = SpinFrames(deploy)
    app.state.spins = spins
    # The stop's own thread: the shared pool may be full of slow requests.
    stopper = app.state.stopper = ThreadPoolExecutor(1, thread_name_prefix="gui-stop")
    stopper.submit(int)  # its thread starts now, not on the first stop

    def client(request: Request) -> str:
        return request.headers.get(CLIENT_HEADER, "")

    @app.post("/api/stop")
    async def stop() -> dict:
        await asyncio.get_running_loop().run_in_executor(stopper, runner.stop_motion)
        return {"stopped": True}

    @app.get("/")
    def index(request: Request) -> Response:
        response = FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})
        if token is not None and request.query_params.get("token"):
            response.set_cookie(COOKIE, token, httponly=True, samesite="strict")
        return response

    @app.get("/favicon.ico")
    def favicon() -> Response:
        return Response(status_code=204)

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/api/state")
    def state(request: Request) -> dict:
        return {
            **hub.state(),
            "control": hub.control.held_by(client(request)),
            "step": runner.brief(),
            "deployment": str(deploy.root),
        }

    @app.get("/api/stream.mjpg")
    async def stream() -> StreamingResponse:
        period_s = 1.0 / hub.cfg.view_fps

        async def parts():
            seq, next_s = 0, 0.0
            while not hub.closed:
                now = time.monotonic()
                if now < next_s:
                    await asyncio.sleep(next_s - now)
                # Waiting happens on a worker thread: the event loop serves other requests.
                seq, jpeg = await anyio.to_thread.run_sync(hub.wait_jpeg, seq, 1.0)
                if jpeg is None:
                    continue
                next_s = max(next_s, time.monotonic() - period_s) + period_s
                yield (
                    f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                    f"Content-Length: {len(jpeg)}\r\n\r\n".encode()
                    + jpeg
                    + b"\r\n"
                )

        return StreamingResponse(
            parts(),
            media_type=f"multipart/x-mixed-replace; boundary={BOUNDARY}",
            headers={"Cache-Control": "no-store"},
        )

    @app.get("/api/frame.jpg")
    def frame() -> Response:
        _, jpeg = hub.wait_jpeg(0, 2.0)
        if jpeg is None:
            raise ConflictError("no camera frame yet")
        return Response(jpeg, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    _drawn_routes(app, hub, deploy)
    _robot_routes(app, hub, deploy, robots or [])

    @app.post("/api/teleop")
    def teleop(request: Request, command: TeleopIn) -> dict:
        sent = hub.teleop(client(request), command.v_mps, command.omega_radps)
        return {"sent": {"v_mps": sent.v_mps, "omega_radps": sent.omega_radps}}

    @app.post("/api/control/release")
    def release(request: Request) -> dict:
        return {"released": hub.control.release(client(request))}

    @app.post("/api/steps/cancel")
    def cancel() -> dict:
        runner.cancel()
        return runner.status()

    @app.post("/api/steps/{name}")
    def start_step(request: Request, name: StepName, options: StepOptions | None = None) -> dict:
        run = runner.start(name, client(request), options or StepOptions())
        return run.json()

    @app.get("/api/steps")
    def steps() -> dict:
        return runner.status()

    @app.post("/api/spin/{button}")
    def spin_button(request: Request, button: Literal["placed", "spin_done"]) -> dict:
        runner.operator(client(request), button)
        return {"ok": True}

    _spin_routes(app, spins, deploy)
    return app


def _drawn_routes(app: FastAPI, hub: Hub, deploy: Deployment) -> None:
    """The geofence, the path and the deployment's files: plain functions, on threads."""

    @app.get("/api/geofence")
    def get_geofence() -> dict:
        return {"geofence": load_drawn(deploy, "geofence")}

    @app.get("/api/path")
    def get_path() -> dict:
        return {"path": load_drawn(deploy, "path")}

    @app.put("/api/geofence")
    def put_geofence(data: JsonBody) -> dict:
        fence = save_geofence(deploy, data, hub.require_image_wh(), hub.cfg.max_points)
        return {"geofence": fence.model_dump(mode="json", by_alias=True)}

    @app.put("/api/path")
    def put_path(data: JsonBody) -> dict:
        path = save_path(deploy, data, hub.require_image_wh(), hub.cfg.max_points)
        return {"path": path.model_dump(mode="json", by_alias=True)}

    @app.get("/api/files/{rel:path}")
    def deployment_file(rel: str) -> Response:
        root = deploy.root.resolve()
        missing = _error(404, f"{rel}: no such plot or result in the deployment")
        try:
            path = (root / rel).resolve()
            found = root in path.parents and path.suffix in (".png", ".json") and path.is_file()
        except (OSError, ValueError):  # a name too long, or one the file system refuses
            return missing
        if not found:
            return missing
        return FileResponse(path, headers={"Cache-Control": "no-store"})


def _robot_routes(app: FastAPI, hub: Hub, deploy: Deployment, robots: list[RobotEntry]) -> None:
    """Each robot of several: its model and key, and the path drawn for it."""

    def known(name: str) -> str:
        if name not in hub.links:
            raise HTTPException(404, f"no robot {name!r}; the robots are {list(hub.links)}")
        return name

    @app.get("/api/robots")
    def list_robots() -> dict:
        listing = robot_listing(list(hub.links), robots)
        return {"robots": [{**r, "path": load_drawn(deploy, "path", r["name"])} for r in listing]}

    @app.put("/api/robots/{name}/path")
    def put_robot_path(name: str, data: JsonBody) -> dict:
        path = save_path(deploy, data, hub.require_image_wh(), hub.cfg.max_points, known(name))
        return {"path": path.model_dump(mode="json", by_alias=True)}

    @app.delete("/api/robots/{name}/path")
    def delete_robot_path(name: str) -> dict:
        deploy.robot_path_file(known(name)).unlink(missing_ok=True)
        return {"path": None}


def _spin_routes(app: FastAPI, spins: SpinFrames, deploy: Deployment) -> None:
    """The spin annotation panel's requests: plain functions, on threads."""

    @app.get("/api/spins")
    def list_spins() -> dict:
        return spins.listing()

    @app.get("/api/spins/frame/{index}.jpg")
    def spin_frame(index: int) -> Response:
        return Response(spins.frame_jpeg(index), media_type="image/jpeg")

    @app.put("/api/spins/annotations")
    def save_annotations(data: JsonBody) -> dict:
        saved, left_out = spins.save(data)
        return {
            "saved": saved.model_dump(mode="json", by_alias=True),
            "left_out": left_out,
            "file": str(deploy.spin_annotations),
        }

    @app.post("/api/spins/boxes")
    def spin_boxes(data: JsonBody) -> Response:
        # A box per frame of the spin: the answer is rendered here, on the worker thread.
        return JSONResponse(spins.boxes(data))
