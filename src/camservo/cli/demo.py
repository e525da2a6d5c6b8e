"""`camservo demo`: the whole deployment in the simulator, end to end, with no human."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.table import Table

from camservo.cli.events import console, make_sink
from camservo.cli.events import report as keep_result


def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="a new folder for the run")] = Path(
        "runs/demo"
    ),
    room: Annotated[str, typer.Option(help="simulated room")] = "office_1",
    robot: Annotated[str, typer.Option(help="built-in robot name or URDF path")] = "turtlebot2",
    profile: Annotated[
        Literal["default", "small"],
        typer.Option(help="default: 640x480, about 10 min; small: the end-to-end test's, shorter"),
    ] = "default",
    seed: Annotated[int, typer.Option(min=0, help="the simulator's seed")] = 0,
) -> None:
    """Spin, label, train the detector, wander, label, train orientation, follow, report."""
    from camservo.deploy.demo import run_demo
    from camservo.events import Event, Result

    shown = make_sink(console)

    def sink(event: Event) -> None:
        if isinstance(event, Result) and event.step == "demo":
            figures = event.figures
            console.print(f"[bold]{figures['step']}[/bold] done in {figures['seconds']:.0f} s")
        else:
            shown(event)

    report = run_demo(out, room, robot, profile, seed, sink)
    table = Table(title=f"camservo demo: {room}, {robot}, {profile}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    for k, v in report.figures.items():
        table.add_row(k, f"{v:.3f}" if isinstance(v, float) else str(v))
    table.add_row("total time (s)", f"{report.total_s:.0f}")
    console.print(table)
    written = report.root / "report.md"
    console.print(f"report: {written}")
    figures = {**report.figures, "total_s": report.total_s, "report": str(written)}
    keep_result(Result("demo", figures, f"report: {written}"))
