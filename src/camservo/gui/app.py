"""The HTTP API and the page: FastAPI over one Hub and one StepRunner.

Every request must carry the session's token when it has one (header
`Authorization: Bearer TOKEN`, `?token=TOKEN`, or the cookie the page gets when opened
with `?token=`); without it, 401. Requests that move the robot name their client
(`X-Camservo-Client`) and are refused with 409 while another client holds control. The
stop is never refused to anyone who may use the page.
"""

from __future__ import annotations

import asyncio
import json
import secrets
import time
from pathlib import Path
from typing import Literal
from urllib.parse import parse_qs, urlsplit

import anyio
from fastapi import FastAPI, Request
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

from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.gui.drawn import DrawnError, SpinFrames, load_drawn, save_geofence, save_path
from camservo.gui.hub import ConflictError, Hub
from camservo.gui.steps import StepName, StepOptions, StepRunner

STATIC = Path(__file__).parent / "static"
COOKIE = "camservo_token"
CLIENT_HEADER = "x-camservo-client"
MAX_BODY_BYTES = 1 << 20
BOUNDARY = "camservoframe"


class TeleopIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    v_mps: float = Field(allow_inf_nan=False)
    omega_radps: float = Field(allow_inf_nan=False)


class TokenGate:
    """ASGI middleware: the token rule, a same-origin rule and a body size limit.

    The same-origin rule keeps other web sites open in the operator's browser from
    driving the robot through it (a page on another origin may send requests to
    127.0.0.1 but not read or forge this one's Origin).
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

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.lower(): v for k, v in scope["headers"]}
        refusal: Response | None = None
        if not self._authorised(scope, headers):
            refusal = PlainTextResponse(
                "401: this camservo GUI needs its token (open it with ?token=TOKEN, or send "
                "Authorization: Bearer TOKEN)",
                status_code=401,
                headers={"WWW-Authenticate": "Bearer"},
            )
        elif b"origin" in headers and urlsplit(headers[b"origin"].decode()).netloc != headers.get(
            b"host", b""
        ).decode("latin-1"):
            refusal = PlainTextResponse("403: requests from another origin", status_code=403)
        elif int(headers.get(b"content-length", b"0") or 0) > MAX_BODY_BYTES:
            refusal = PlainTextResponse("413: request body over 1 MiB", status_code=413)
        if refusal is not None:
            await refusal(scope, receive, send)
            return
        await self.app(scope, receive, send)


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def create_app(hub: Hub, runner: StepRunner, deploy: Deployment, token: str | None) -> FastAPI:
    """The GUI's app; token None: no token asked (loopback only, see server.py)."""
    app = FastAPI(title="camservo", docs_url=None, redoc_url=None, openapi_url=None)
    app.add_middleware(TokenGate, token=token)
    spins = SpinFrames(deploy)
    app.state.spins = spins

    @app.exception_handler(ConflictError)
    async def _conflict(request: Request, err: ConflictError) -> JSONResponse:
        return _error(409, str(err))

    @app.exception_handler(DrawnError)
    async def _drawn(request: Request, err: DrawnError) -> JSONResponse:
        return _error(422, str(err))

    @app.exception_handler(CamservoError)
    async def _camservo(request: Request, err: CamservoError) -> JSONResponse:
        return _error(400, str(err))

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, err: RequestValidationError) -> JSONResponse:
        parts = []
        for e in err.errors():
            where = ".".join(str(x) for x in e["loc"] if x != "body") or "body"
            parts.append(f"{where}: {e['msg']}")
        return _error(422, f"{request.url.path}: {'; '.join(parts)}")

    def client(request: Request) -> str:
        return request.headers.get(CLIENT_HEADER, "")

    async def body(request: Request) -> object:
        try:
            return json.loads(await request.body())
        except (ValueError, UnicodeDecodeError) as err:
            raise DrawnError(f"{request.url.path}: the body is not valid JSON") from err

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

    @app.get("/api/geofence")
    def get_geofence() -> dict:
        return {"geofence": load_drawn(deploy, "geofence")}

    @app.get("/api/path")
    def get_path() -> dict:
        return {"path": load_drawn(deploy, "path")}

    @app.put("/api/geofence")
    async def put_geofence(request: Request) -> dict:
        data = await body(request)
        wh = hub.require_image_wh()
        fence = save_geofence(deploy, data, wh, hub.cfg.max_points)
        return {"geofence": fence.model_dump(mode="json", by_alias=True)}

    @app.put("/api/path")
    async def put_path(request: Request) -> dict:
        data = await body(request)
        path = save_path(deploy, data, hub.require_image_wh(), hub.cfg.max_points)
        return {"path": path.model_dump(mode="json", by_alias=True)}

    @app.post("/api/teleop")
    def teleop(request: Request, command: TeleopIn) -> dict:
        sent = hub.teleop(client(request), command.v_mps, command.omega_radps)
        return {"sent": {"v_mps": sent.v_mps, "omega_radps": sent.omega_radps}}

    @app.post("/api/stop")
    def stop() -> dict:
        runner.stop_motion()
        return {"stopped": True}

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

    @app.get("/api/spins")
    def list_spins() -> dict:
        return spins.listing()

    @app.get("/api/spins/frame/{index}.jpg")
    def spin_frame(index: int) -> Response:
        return Response(spins.frame_jpeg(index), media_type="image/jpeg")

    @app.put("/api/spins/annotations")
    async def save_annotations(request: Request) -> dict:
        saved, left_out = spins.save(await body(request))
        return {
            "saved": saved.model_dump(mode="json", by_alias=True),
            "left_out": left_out,
            "file": str(deploy.spin_annotations),
        }

    @app.post("/api/spins/boxes")
    async def spin_boxes(request: Request) -> dict:
        return spins.boxes(await body(request))

    @app.get("/api/files/{rel:path}")
    def deployment_file(rel: str) -> Response:
        root = deploy.root.resolve()
        path = (root / rel).resolve()
        if root not in path.parents or path.suffix not in (".png", ".json") or not path.is_file():
            return _error(404, f"{rel}: no such plot or result in the deployment")
        return FileResponse(path, headers={"Cache-Control": "no-store"})

    return app
