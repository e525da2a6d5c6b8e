"""The deployment's steps on the command line: `camservo spin`, `label ...`, `train ...`,
`wander`, `follow`. Each is the library's step function on the deployment's devices, its
events shown by `camservo.cli.events`. What a step needs loads when it runs (`-h` and
the robot agent load none of it)."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import typer

from camservo.cli.events import console, make_sink
from camservo.cli.outcome import follow_exit_code
from camservo.cli.params import (
    DeployDomainOpt,
    DeployMsgTypeOpt,
    DeployWireOpt,
    DeviceKindName,
    folder_name,
    message_fields,
    number,
    positive,
    zenoh_flags,
    zenoh_key,
)
from camservo.cli.sim import ConfigOpt, RobotOpt, RoomOpt, SeedOpt, resolve_config

if TYPE_CHECKING:
    from camservo.deployment import Deployment, DeploymentConfig
    from camservo.paths import DeploymentPaths

DeployOpt = Annotated[Path, typer.Option("--deployment", "-d", help="the deployment's folder")]
DevicesOpt = Annotated[
    DeviceKindName | None,
    typer.Option("--devices", help="sim, sim_service or real; the deployment's devices.kind"),
]
CameraOpt = Annotated[
    str | None,
    typer.Option(help="a real camera: USB index, RTSP/HTTP URL or video file (implies real)"),
]
ZenohConnectOpt = Annotated[
    list[str] | None, typer.Option(help="Zenoh endpoint of the robot (repeatable)")
]
KeyOpt = Annotated[
    str | None, typer.Option(callback=zenoh_key, help="Zenoh key of the commands (cmd_vel)")
]
EpochsOpt = Annotated[int | None, typer.Option(min=1, help="training epochs")]

label_app = typer.Typer(
    help="Make training labels from recordings.", no_args_is_help=True, rich_markup_mode=None
)
train_app = typer.Typer(
    help="Train the deployment's networks.", no_args_is_help=True, rich_markup_mode=None
)


def with_devices(
    deploy: Deployment,
    cfg: DeploymentConfig,
    kind: str | None,
    camera: str | None,
    zenoh_connect: list[str] | None,
    key: str | None,
    zenoh_settings: dict[str, Any] | None = None,
    message: dict[str, object] | None = None,
) -> DeploymentConfig:
    """cfg with the command line's devices on top, written back to the deployment.

    message: the robot message's fields the command line set (`params.message_fields`)."""
    from pydantic import ValidationError

    from camservo.config import describe_validation_error
    from camservo.deploy.devices import override_devices
    from camservo.errors import CamservoError

    try:
        devices = override_devices(
            cfg.devices, kind, camera, zenoh_connect, key, zenoh=zenoh_settings, **(message or {})
        )
    except ValidationError as err:
        raise CamservoError(f"devices: {describe_validation_error(err)}") from err
    cfg = cfg.model_copy(update={"devices": devices})
    deploy.save_config(cfg)
    return cfg


def _open(root: Path, create: bool = False) -> Deployment:
    from camservo.deployment import open_deployment

    return open_deployment(root, create=create)


# What every command that moves the robot says of its message (the flags' help has more).
MOVES_HELP = (
    "Commands go out as ROS 2 TwistStamped (the Jazzy default) unless the deployment's "
    "devices.robot.msg_type or --msg-type says Twist; over a zenoh-bridge-ros2dds (or "
    "camservo robot-agent) by default, or with --wire rmw_zenoh straight to a robot running "
    "ROS 2's rmw_zenoh, which needs no bridge."
)


def _moves(command):
    """The command's help with MOVES_HELP after its first paragraph."""
    first, _, rest = inspect.cleandoc(command.__doc__ or "").partition("\n\n")
    command.__doc__ = "\n\n".join(part for part in (first, MOVES_HELP, rest) if part)
    return command


def _updated(config, **chosen):
    """config with the options given (not None) on top, validated."""
    from pydantic import ValidationError

    from camservo.config import describe_validation_error
    from camservo.errors import CamservoError

    updates = {k: v for k, v in chosen.items() if v is not None}
    try:
        return config.model_validate({**config.model_dump(), **updates})
    except ValidationError as err:
        raise CamservoError(describe_validation_error(err)) from err


@_moves
@zenoh_flags(listens=False)
def spin(
    deployment: DeployOpt,
    room: RoomOpt = None,
    robot: RobotOpt = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    simulated_operator: Annotated[
        bool,
        typer.Option(help="in the simulator, also draw the operator's boxes (true box + noise)"),
    ] = True,
    devices: DevicesOpt = None,
    camera: CameraOpt = None,
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = None,
    msg_type: DeployMsgTypeOpt = None,
    wire: DeployWireOpt = None,
    ros_domain_id: DeployDomainOpt = None,
    spin_seconds: Annotated[
        float | None,
        typer.Option(
            callback=positive,
            help="end each spin after this long instead of on Enter (a robot whose turn "
            "rate is known)",
        ),
    ] = None,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Spin the robot on the spot at several places and record it.

    In the simulator the simulated operator places the robot and draws the boxes; on a
    real robot the operator places it and says at the console when each spin is done.
    """
    from camservo.deploy.devices import open_devices
    from camservo.io.devices import TimedOperator
    from camservo.spin.procedure import spin as spin_step

    deploy = _open(deployment, create=True)
    current = deploy.load_config()
    # The deployment's own simulator settings, with the command line's on top.
    sim_cfg = resolve_config(config, room, robot, seed, base=current.sim)
    cfg = current.model_copy(update={"sim": sim_cfg})
    message = message_fields(msg_type, wire, ros_domain_id)
    cfg = with_devices(deploy, cfg, devices, camera, zenoh_connect, key, zenoh_settings, message)
    operator = TimedOperator(spin_seconds) if spin_seconds is not None else None
    sink = make_sink(console)
    with open_devices(cfg, sink, operator, draw_boxes=simulated_operator) as opened:
        spin_step(deploy, opened, cfg.spin, sink)


@label_app.command("spins")
def label_spins(
    deployment: DeployOpt,
    method: Annotated[
        Literal["linear", "motion"] | None,
        typer.Option(help="linear (the paper's) or motion (refined against the still camera)"),
    ] = None,
) -> None:
    """A box for every spin frame from the two drawn per spin; calibrates the turn model."""
    from camservo.spin.steps import label_spins as run

    deploy = _open(deployment)
    cfg = deploy.load_config()
    cfg = cfg.model_copy(update={"spin": _updated(cfg.spin, interpolation=method)})
    run(deploy, cfg.spin.interpolation, make_sink(console))
    deploy.save_config(cfg)


@train_app.command("detector")
def train_detector(
    deployment: DeployOpt,
    images: Annotated[
        str | None,
        typer.Option(help="learn from a folder or glob of pictures with YOLO labels, not spins"),
    ] = None,
    classes: Annotated[
        str | None,
        typer.Option(help="with --images: the label classes that are the robot, e.g. 1,3"),
    ] = None,
    video: Annotated[
        Path | None, typer.Option(help="learn from a video with boxes drawn on a few frames")
    ] = None,
    boxes: Annotated[
        Path | None, typer.Option(help="with --video: its drawn boxes (camservo.video_boxes JSON)")
    ] = None,
    steps: Annotated[int | None, typer.Option(min=1, help="gradient steps at most")] = None,
    epochs: EpochsOpt = None,
    model: Annotated[
        str | None,
        typer.Option(help="base, lite0 (ImageNet features), model yaml (from scratch) or .pt"),
    ] = None,
    crop_px: Annotated[
        int | None,
        typer.Option(min=1, help="training crop size in pixels (default: from the boxes)"),
    ] = None,
    spins_of: Annotated[
        list[str] | None,
        typer.Option(
            "--spins-of",
            help="another robot model's spins, MODEL=DEPLOYMENT (repeat): a class each",
        ),
    ] = None,
) -> None:
    """Train the YOLO robot detector (on the labelled spins by default); exports ONNX beside it.

    Training stops at a validation plateau or after --steps; a detector that validates
    below the deployment's detector.min_val_map50 fails the step. With --spins-of, the
    detector learns each robot model as a class of its own (several robots)."""
    from camservo.detect.steps import DetectorInput
    from camservo.detect.steps import train_detector as run
    from camservo.errors import CamservoError
    from camservo.events import Message

    if (images is not None) + (video is not None) > 1:
        raise CamservoError("train detector: --images or --video, not both")
    if (video is None) != (boxes is None):
        raise CamservoError("train detector: --video and --boxes go together")
    deploy = _open(deployment)
    cfg = deploy.load_config()
    detector = _updated(cfg.detector, steps=steps, epochs=epochs, model=model, crop_px=crop_px)
    if spins_of:
        detector = _updated(detector, **_other_models(cfg, detector.robot_model, spins_of))
    cfg = cfg.model_copy(update={"detector": detector})
    source = DetectorInput(images, _class_ids(classes), video, boxes)
    sink = make_sink(console)
    if detector.model.endswith(".yaml"):
        start = f"{detector.model} from random weights (offline: nothing to download)"
    elif detector.model == "base":
        start = "from camservo's base detector (the simulator's robots and rooms)"
    elif detector.model == "lite0":
        start = "from EfficientNet-Lite0's ImageNet features (its neck and head: random)"
    else:
        start = f"from {detector.model}"
    sink(Message("train_detector", f"training {start}"))
    run(deploy, detector, sink, source)
    deploy.save_config(cfg)


def _other_models(cfg, robot_model: str, spins_of: list[str]) -> dict[str, object]:
    """robot_model (the first robot's model where not set) and other_models from
    --spins-of MODEL=DEPLOYMENT options."""
    from camservo.deploy.devices import robot_entries
    from camservo.errors import CamservoError

    others = {}
    for item in spins_of:
        model, sep, folder = item.partition("=")
        if not sep or not model.strip() or not folder.strip():
            raise CamservoError(f"--spins-of {item!r}: want MODEL=DEPLOYMENT, e.g. minibot=runs/b")
        others[model.strip()] = str(Path(folder.strip()).resolve())
    own = robot_model or robot_entries(cfg)[0].model
    if not own:
        raise CamservoError(
            "--spins-of: name this deployment's robot model (detector.robot_model, or the "
            "first robot's model in devices.robots)"
        )
    return {"robot_model": own, "other_models": others}


def _class_ids(text: str | None) -> tuple[int, ...] | None:
    from camservo.errors import CamservoError

    if text is None:
        return None
    try:
        ids = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise CamservoError(f"--classes {text!r}: want class ids like 1 or 1,3") from None
    if not ids or min(ids) < 0:
        raise CamservoError(f"--classes {text!r}: want class ids like 1 or 1,3")
    return ids


@_moves
@zenoh_flags(listens=False)
def wander(
    deployment: DeployOpt,
    minutes: Annotated[
        float | None,
        typer.Option(
            callback=positive, help="how long to wander at most (the deployment's wander.minutes)"
        ),
    ] = None,
    learn: Annotated[
        bool | None,
        typer.Option(
            help="train the heading network meanwhile and stop once it stops improving "
            "(the deployment's wander.learn_heading)"
        ),
    ] = None,
    devices: DevicesOpt = None,
    camera: CameraOpt = None,
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = None,
    msg_type: DeployMsgTypeOpt = None,
    wire: DeployWireOpt = None,
    ros_domain_id: DeployDomainOpt = None,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Wander inside the geofence on the trained detector alone, recording it."""
    from camservo.deploy.devices import open_devices
    from camservo.wander.step import wander as wander_step

    deploy = _open(deployment)
    cfg = deploy.load_config()
    wander_cfg = _updated(cfg.wander, minutes=minutes, learn_heading=learn)
    cfg = cfg.model_copy(update={"wander": wander_cfg})
    message = message_fields(msg_type, wire, ros_domain_id)
    cfg = with_devices(deploy, cfg, devices, camera, zenoh_connect, key, zenoh_settings, message)
    sink = make_sink(console)
    with open_devices(cfg, sink) as opened:
        wander_step(deploy, opened, cfg.wander, sink, heading=cfg.heading_training())


@label_app.command("orientation")
def label_orientation(deployment: DeployOpt) -> None:
    """Heading labels from the vector between detected boxes a short time apart."""
    from camservo.orient.steps import label_orientation as run

    deploy = _open(deployment)
    cfg = deploy.load_config()
    run(deploy, cfg.orient_labels, events=make_sink(console))
    deploy.save_config(cfg)


@train_app.command("orientation")
def train_orientation(
    deployment: DeployOpt,
    epochs: EpochsOpt = None,
    scarce: Annotated[bool, typer.Option(help="train on the first 5 minutes only")] = False,
    name: Annotated[
        str, typer.Option(callback=folder_name, help="folder of this model under orient/")
    ] = "model",
) -> None:
    """Train the orientation estimator on the wander labels; exports ONNX beside it."""
    from camservo.orient.steps import train_orientation_step

    deploy = _open(deployment)
    cfg = deploy.load_config()
    orient = _updated(cfg.orient, epochs=epochs, scarce_minutes=5.0 if scarce else None)
    train_orientation_step(deploy, orient, name, events=make_sink(console))
    deploy.save_config(cfg.model_copy(update={"orient": orient}))


def robot_paths(args: list[str], deploy: DeploymentPaths) -> dict[str, Path]:
    """--path NAME=FILE (or NAME: the path drawn for it on the page) by robot name; one
    line for a malformed or repeated one."""
    import re

    from camservo.config import ROBOT_NAME
    from camservo.errors import CamservoError

    out: dict[str, Path] = {}
    for arg in args:
        name, sep, file = arg.partition("=")
        well_formed = bool(name and file) if sep else re.fullmatch(ROBOT_NAME, arg) is not None
        if not well_formed:
            raise CamservoError(
                f"--path {arg!r}: give NAME=FILE (e.g. robot1=path1.json) or a robot's NAME "
                "(the path drawn for it on the page)"
            )
        if name in out:
            raise CamservoError(f"--path: robot {name!r} is given two paths")
        out[name] = Path(file) if sep else deploy.robot_path_file(name)
    return out


def _follow_fleet(deploy, cfg: DeploymentConfig, files: dict[str, Path], max_seconds, sink):
    """Several robots, each along its own path (camservo.fleet.step)."""
    from camservo.deploy.devices import open_devices
    from camservo.fleet.step import FleetFollowOptions, deployment_look, follow_fleet, load_paths

    paths = load_paths(files)
    options = FleetFollowOptions(
        follow=cfg.follow, safety=cfg.safety, fleet=cfg.fleet, max_seconds=max_seconds
    )
    look = deployment_look(deploy, cfg.tracker_fps(), cfg.tracker)
    with open_devices(cfg, sink) as opened:
        return follow_fleet(deploy, opened, paths, options, look, sink)


def refuse_footage(deployment: Path, camera: str | None, cfg: DeploymentConfig) -> None:
    """One line, before anything moves, when follow's camera is footage: a recorded
    picture does not answer the robot's moves, and a file ends mid-path."""
    from camservo.errors import CamservoError
    from camservo.io.footage import is_footage

    if camera is None and cfg.devices.kind == "real" and cfg.devices.camera is not None:
        camera = cfg.devices.camera.source
    if camera is not None and is_footage(camera):
        raise CamservoError(
            f"follow: camera {camera!r} is footage (a video file, an image folder or a bag), "
            "not a live camera, so there is no robot in it to follow; to run the detector and "
            f"heading network on it, use camservo track -d {deployment} {camera}"
        )


@_moves
@zenoh_flags(listens=False)
def follow(
    deployment: DeployOpt,
    devices: DevicesOpt = None,
    camera: CameraOpt = None,
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = None,
    msg_type: DeployMsgTypeOpt = None,
    wire: DeployWireOpt = None,
    ros_domain_id: DeployDomainOpt = None,
    seed: Annotated[int | None, typer.Option(min=0, help="simulator: the run's seed")] = None,
    max_seconds: Annotated[
        float, typer.Option(callback=number(gt=0, le=7200), help="give up after this long")
    ] = 600.0,
    path: Annotated[
        list[str] | None,
        typer.Option(
            "--path",
            help="NAME=FILE, or NAME for the path drawn for it on the page: that robot's own "
            "path; once per robot (several robots)",
        ),
    ] = None,
    zenoh_settings: dict[str, Any] | None = None,
) -> None:
    """Follow the path (follow/path.json) with the trained detector and orientation model;
    with --path NAME=FILE once per robot, several robots each along its own path.

    Exits with 3 when a robot stopped for a fault before the last corner (a safety stop
    that latched or did not clear within safety.give_up_s, the robot link failing, or
    --max-seconds passing)."""
    from camservo.control.step import FollowOptions
    from camservo.control.step import follow as follow_step
    from camservo.deploy.devices import open_devices

    deploy = _open(deployment)
    cfg = deploy.load_config()
    refuse_footage(deployment, camera, cfg)
    cfg = cfg.model_copy(update={"sim": _updated(cfg.sim, seed=seed)})
    message = message_fields(msg_type, wire, ros_domain_id)
    cfg = with_devices(deploy, cfg, devices, camera, zenoh_connect, key, zenoh_settings, message)
    sink = make_sink(console)
    if path:
        summary = _follow_fleet(deploy, cfg, robot_paths(path, deploy), max_seconds, sink)
    else:
        options = FollowOptions(follow=cfg.follow, safety=cfg.safety)
        options = _updated(options, max_seconds=max_seconds)
        with open_devices(cfg, sink) as opened:
            summary = follow_step(deploy, opened, options, sink)
    code = follow_exit_code(summary)
    if code:
        raise typer.Exit(code)
