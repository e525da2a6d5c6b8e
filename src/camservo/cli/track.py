"""`camservo track`: the deployment's perception on footage, no robot, poses to CSV and MCAP.

A thin layer over `camservo.perception.track.track`; what it needs loads when it runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from camservo.cli.events import console, make_sink

DEFAULT_OUT_DIR = "track"  # DEPLOY/track/<source's name>, numbered when taken


def default_out(root: Path, source: str) -> Path:
    """DEPLOY/track/<name of the source>, with a number when its CSV or bag is there."""
    stem = Path(source.rstrip("/")).stem.replace("*", "") or "footage"
    if not stem.replace("_", "").replace("-", "").isalnum():
        stem = "camera"
    base = root / DEFAULT_OUT_DIR / stem
    k, out = 1, base
    while out.exists() or out.with_name(out.name + ".csv").exists():
        k += 1
        out = base.with_name(f"{base.name}_{k}")
    return out


def track(
    deployment: Annotated[
        Path, typer.Option("--deployment", "-d", help="the deployment's folder (its models)")
    ],
    source: Annotated[
        str,
        typer.Argument(
            help="a video file, a folder or glob of images, a rosbag2/MCAP bag, or a live "
            "camera: USB index, /dev/videoN, RTSP/HTTP URL or GStreamer pipeline"
        ),
    ],
    topic: Annotated[
        str | None, typer.Option(help="the bag's image topic (needed when it has several)")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="write PREFIX.csv and the bag PREFIX/ (default DEPLOY/track/NAME)"),
    ] = None,
    max_frames: Annotated[
        int | None, typer.Option(min=1, help="stop after this many frames (a live camera)")
    ] = None,
    start_s: Annotated[
        float, typer.Option(min=0, help="stamp of a video's or image folder's first frame, s")
    ] = 0.0,
    image_fps: Annotated[
        float, typer.Option(min=0.001, help="frame rate of an image folder's stamps")
    ] = 30.0,
    perception: Annotated[
        str | None,
        typer.Option(hidden=True, help="'module:function' giving the perception (tests)"),
    ] = None,
) -> None:
    """Run the deployment's detector and heading network on footage, no robot.

    Every frame of a file, an image folder or a bag is seen, in order, none dropped; a
    live camera gives its newest frame. Writes PREFIX.csv (a row per frame) and PREFIX/,
    an MCAP bag with the images and each pose as Foxglove image annotations and
    vision_msgs detections. Ctrl-C ends it with both files complete.
    """
    from camservo.cli.deploy import _open, _updated
    from camservo.perception.track import TrackOptions
    from camservo.perception.track import track as track_step

    deploy = _open(deployment)
    cfg = deploy.load_config()
    options = _updated(
        TrackOptions(point=cfg.follow.point),
        topic=topic,
        max_frames=max_frames,
        start_s=start_s,
        image_fps=image_fps,
    )
    stand_in = None
    if perception is not None:
        from camservo.gui.server import load_perception_factory

        stand_in = load_perception_factory(perception)(deploy)
    prefix = out if out is not None else default_out(deploy.root, source)
    track_step(deploy, source, prefix, options, make_sink(console), stand_in)
