"""The deployment steps: `camservo spin`, `camservo label spins`, `camservo train detector`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.console import Console

from camservo.cli.sim import ConfigOpt, RobotOpt, RoomOpt, SeedOpt, resolve_config
from camservo.deployment import DeploymentConfig, open_deployment

console = Console(soft_wrap=True)
DeployOpt = Annotated[Path, typer.Option("--deployment", "-d", help="the deployment's folder")]

CameraOpt = Annotated[
    str | None,
    typer.Option(help="USB index, RTSP/HTTP URL or video file; the simulator if not given"),
]
RobotLinkOpt = Annotated[Literal["zenoh"], typer.Option(help="how commands reach the robot")]
ZenohConnectOpt = Annotated[
    list[str] | None, typer.Option(help="Zenoh endpoint of the robot (repeatable)")
]
KeyOpt = Annotated[str, typer.Option(help="Zenoh key of the commands")]


def zenoh_link(connect: list[str] | None, key: str):
    """The robot link of --zenoh-connect and --key: a client of the given endpoints."""
    from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig

    zenoh_cfg = ZenohConfig(connect=connect or ["tcp/127.0.0.1:7447"], listen=[])
    return ZenohLinkConfig(key=key, zenoh=zenoh_cfg)


label_app = typer.Typer(help="Make training labels from recordings.", no_args_is_help=True)
train_app = typer.Typer(help="Train the deployment's networks.", no_args_is_help=True)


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
    camera: CameraOpt = None,
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = "cmd_vel",
    spin_seconds: Annotated[
        float | None,
        typer.Option(
            help="real robot: end each spin after this long instead of on Enter "
            "(a robot whose turn rate is known)"
        ),
    ] = None,
) -> None:
    """Spin the robot on the spot at several places and record it.

    In the simulator the procedure is scripted; with --camera the operator places the
    robot and says at the console when each spin is complete.
    """
    deploy = open_deployment(deployment, create=True)
    if camera is not None:
        from camservo.io.camera import CameraConfig
        from camservo.spin.real import spin_real

        session, interrupted = spin_real(
            deploy, CameraConfig(source=camera), zenoh_link(zenoh_connect, key), spin_seconds
        )
        state = "interrupted, kept" if interrupted else "recorded"
        console.print(
            f"{state} {len(session.spins)} spins in {deploy.spin_recording}; next, draw a box "
            f"on each spin's first and last frame into {deploy.spin_annotations}"
        )
        return
    from camservo.sim.spin_operator import spin_in_sim

    current = deploy.load_config()
    # The deployment's own simulator settings, with the command line's on top.
    sim_cfg = resolve_config(config, room, robot, seed, base=current.sim)
    deploy.save_config(current.model_copy(update={"sim": sim_cfg}))
    session = spin_in_sim(deploy, simulated_operator)
    console.print(f"recorded {len(session.spins)} spins in {deploy.spin_recording}")
    if simulated_operator:
        console.print(
            f"simulated operator drew {2 * len(session.spins)} boxes: {deploy.spin_annotations}"
        )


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

    deploy = open_deployment(deployment)
    cfg: DeploymentConfig = deploy.load_config()
    if method is not None:
        cfg = cfg.model_copy(update={"spin": cfg.spin.model_copy(update={"interpolation": method})})
    summary = run(deploy, cfg.spin.interpolation)
    deploy.save_config(cfg)
    rot = summary.rotation
    console.print(
        f"labelled {len(summary.labels.frames)} frames ({summary.labels.method}, "
        f"{summary.fallbacks} kept the linear box); turn model {rot.s_per_rad:.3f} s/rad "
        f"+- {rot.s_per_rad_std:.3f} at {rot.commanded_omega_radps:g} rad/s commanded"
    )


@train_app.command("detector")
def train_detector(
    deployment: DeployOpt,
    epochs: Annotated[int | None, typer.Option(help="training epochs")] = None,
    model: Annotated[
        str | None, typer.Option(help="model yaml (from scratch) or .pt weights")
    ] = None,
    crop_px: Annotated[int | None, typer.Option(help="training crop size in pixels")] = None,
) -> None:
    """Train the YOLO robot detector on the labelled spins; exports ONNX beside it."""
    from camservo.detect.steps import train_detector as run

    deploy = open_deployment(deployment)
    cfg: DeploymentConfig = deploy.load_config()
    chosen = {"epochs": epochs, "model": model, "crop_px": crop_px}
    updates = {k: v for k, v in chosen.items() if v is not None}
    cfg = cfg.model_copy(
        update={"detector": cfg.detector.model_validate({**cfg.detector.model_dump(), **updates})}
    )
    if not cfg.detector.model.endswith(".pt"):
        console.print(
            f"training {cfg.detector.model} from random weights (offline: nothing to download)"
        )
    summary = run(deploy, cfg.detector)
    deploy.save_config(cfg)
    console.print(
        f"detector: val mAP50 {summary.map50:.3f}, recall {summary.recall:.3f} on "
        f"{summary.val_images} held-out crops; trained in {summary.train_s:.0f} s; "
        f"{summary.weights}, {summary.onnx}"
    )


def wander(
    deployment: DeployOpt,
    minutes: Annotated[float, typer.Option(help="how long to wander")] = 45.0,
    camera: CameraOpt = None,
    robot: RobotLinkOpt = "zenoh",
    zenoh_connect: ZenohConnectOpt = None,
    key: KeyOpt = "cmd_vel",
) -> None:
    """Wander inside the geofence on the trained detector alone, recording it."""
    deploy = open_deployment(deployment)
    if camera is None:
        from camservo.sim.wander_sim import wander_in_sim

        summary = wander_in_sim(deploy, minutes)
    else:
        from camservo.io.camera import CameraConfig
        from camservo.wander.real import wander_real

        summary = wander_real(
            deploy, CameraConfig(source=camera), zenoh_link(zenoh_connect, key), minutes
        )
    state = "interrupted, kept" if summary.interrupted else "recorded"
    console.print(
        f"{state} {summary.seconds / 60:.1f} min of wandering in {deploy.wander_recording}: "
        f"{summary.turns} turns, robot detected in {100 * summary.detected_share:.1f} % of "
        f"frames, {summary.blind_stops} stops for lack of detection"
    )
    if summary.stall_stops:
        console.print(
            f"[yellow]stopped {summary.stall_stops} times because the robot's box stood still "
            "while it drove: the detector followed something else, or the robot was blocked"
        )


@label_app.command("orientation")
def label_orientation(deployment: DeployOpt) -> None:
    """Heading labels from the vector between detected boxes a short time apart."""
    from camservo.orient.steps import label_orientation as run

    deploy = open_deployment(deployment)
    cfg = deploy.load_config()
    labels = run(deploy, cfg.orient_labels)
    deploy.save_config(cfg)
    console.print(
        f"labelled {labels.labelled.size} of {len(labels.times_s)} frames "
        f"(interval {cfg.orient_labels.interval_s:g} s, at least "
        f"{cfg.orient_labels.min_move_px:g} px of motion): {deploy.orientation_labels}"
    )


@train_app.command("orientation")
def train_orientation(
    deployment: DeployOpt,
    epochs: Annotated[int | None, typer.Option(help="training epochs")] = None,
    scarce: Annotated[bool, typer.Option(help="train on the first 5 minutes only")] = False,
    name: Annotated[str, typer.Option(help="folder of this model under orient/")] = "model",
) -> None:
    """Train the orientation estimator on the wander labels; exports ONNX beside it."""
    from camservo.orient.steps import train_orientation_step

    deploy = open_deployment(deployment)
    cfg = deploy.load_config()
    updates: dict[str, object] = {}
    if epochs is not None:
        updates["epochs"] = epochs
    if scarce:
        updates["scarce_minutes"] = 5.0
    orient = cfg.orient.model_validate({**cfg.orient.model_dump(), **updates})
    metrics = train_orientation_step(deploy, orient, name)
    deploy.save_config(cfg.model_copy(update={"orient": orient}))
    test = metrics["test_vs_labels"] or {}
    console.print(
        f"orientation model {name}: test median {test.get('median_deg', float('nan')):.2f} deg "
        f"against the labels, trained in {metrics['train_min']:.1f} min: {metrics['onnx']}"
    )
