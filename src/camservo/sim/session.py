"""What the `camservo sim` commands do: snapshots, the room contact sheet, recordings."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from rich.progress import Progress, track

from camservo.config import write_config
from camservo.errors import CamservoError
from camservo.interrupt import stop_on_signals
from camservo.io.recording import Recorder
from camservo.sim.config import SimConfig
from camservo.sim.devices import SimCamera, SimRobot
from camservo.sim.drive import make_drive
from camservo.sim.rooms import ROOMS, get_room
from camservo.sim.world import Simulation
from camservo.types import Frame, Twist

CONTACT_TILE_WH = (256, 192)


def _check_writable_png(out: Path) -> None:
    if out.suffix.lower() != ".png":
        raise CamservoError(f"snapshot output {str(out)!r} must end in .png")
    if not out.parent.exists():
        raise CamservoError(f"folder {str(out.parent)!r} for the snapshot does not exist")


def render_snapshot(config: SimConfig) -> np.ndarray:
    """One frame of a room with its robot, lit and populated as at time zero."""
    sim = Simulation(config)
    try:
        _, render = sim.capture()
    finally:
        sim.close()
    return render.image_bgr


def snapshot(config: SimConfig, out: Path) -> Path:
    out = Path(out)
    _check_writable_png(out)
    cv2.imwrite(str(out), render_snapshot(config))
    return out


def _label(tile: np.ndarray, text: str) -> np.ndarray:
    tile = tile.copy()
    cv2.rectangle(tile, (0, 0), (tile.shape[1], 18), (0, 0, 0), -1)
    cv2.putText(
        tile, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA
    )
    return tile


def contact_sheet(
    out_dir: Path, base: SimConfig, robots: tuple[str, ...] = ("turtlebot2", "husky")
) -> Path:
    """A snapshot of every room with every robot in out_dir, and contact_sheet.png of them all.

    Rows are robots, columns rooms. The sheet is palette-quantised to stay small enough
    to commit beside the README.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    jobs = [(robot, room) for robot in robots for room in ROOMS]
    tiles: dict[tuple[str, str], np.ndarray] = {}
    for robot, room in track(jobs, description="Rendering rooms"):
        config = base.model_copy(update={"room": room, "robot": robot})
        image = render_snapshot(config)
        cv2.imwrite(str(out_dir / f"{room}_{robot}.png"), image)
        tile = cv2.resize(image, CONTACT_TILE_WH, interpolation=cv2.INTER_AREA)
        tiles[(robot, room)] = _label(tile, f"{ROOMS[room].title} / {robot}")
    for robot in robots:
        rows.append(np.hstack([tiles[(robot, room)] for room in ROOMS]))
    sheet = np.vstack(rows)
    path = out_dir / "contact_sheet.png"
    _write_small_png(sheet, path)
    write_config(base, out_dir / "sim_config.yaml")
    return path


def _write_small_png(image_bgr: np.ndarray, path: Path) -> None:
    from PIL import Image  # Pillow comes with matplotlib; it quantises well.

    rgb = Image.fromarray(cv2.cvtColor(image_bgr, cv2.COLOR_BGR2RGB))
    rgb.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


@dataclass(frozen=True)
class RecordSummary:
    path: Path
    frames: int
    sim_seconds: float
    interrupted: bool


Decide = Callable[[int, Frame], Twist | None]
"""(position of the frame in the recording, frame) -> the command to send, None to finish."""


def drive_recorded(
    sim: Simulation, out: Path, decide: Decide, total: int, describe: Callable[[], str]
) -> tuple[int, bool]:
    """Run the simulator frame by frame, recording camera, truth and commands.

    Closes the simulator. The robot is stopped and the bag closed on every way out;
    Ctrl-C or SIGTERM ends the loop after the frame in hand. Returns (frames written,
    interrupted).
    """
    written = 0
    with (
        sim,
        stop_on_signals() as stop,
        Recorder(out, clock_s=sim.now_s) as rec,
        SimRobot(sim) as robot,
        SimCamera(sim) as cam,
        Progress() as progress,
    ):
        rec.listen(robot)
        task = progress.add_task(describe(), total=total)
        while not stop.requested:
            frame = cam.read()
            rec.write_frame(frame)
            if cam.last_truth_for_evaluation is not None:
                rec.write_truth(cam.last_truth_for_evaluation)
            twist = decide(written, frame)
            written += 1
            progress.update(task, completed=written, description=describe())
            if twist is None:
                break
            rec.write_command(sim.t_s, robot.send(twist))
        rec.write_command(sim.t_s, robot.stop())
    return written, stop.requested


def record(config: SimConfig, seconds: float, drive: str, out: Path) -> RecordSummary:
    """Drive the simulated robot with a script and record camera, commands and truth.

    An interrupted recording keeps what it had and the summary says so.
    """
    if not math.isfinite(seconds) or seconds <= 0:
        raise CamservoError(f"--seconds must be a positive finite number, got {seconds}")
    out = Path(out)
    if out.exists():
        raise CamservoError(f"recording {str(out)!r} already exists; choose a new path")
    if not out.parent.exists():
        raise CamservoError(f"folder {str(out.parent)!r} for the recording does not exist")
    script = make_drive(drive, get_room(config.room).drive_area, config.seed)
    sim = Simulation(config)
    n_frames = max(1, round(seconds * config.camera.fps))

    def decide(position: int, frame: Frame) -> Twist | None:
        return script(sim.t_s, sim.state) if position + 1 < n_frames else None

    written, interrupted = drive_recorded(
        sim, out, decide, n_frames, lambda: f"Recording {out.name}"
    )
    write_config(config, out / "sim_config.yaml")
    return RecordSummary(out, written, written / config.camera.fps, interrupted)
