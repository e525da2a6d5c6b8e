"""What each follow run's recording kept: read back after the soak, matched to its run.

A run's recording is the one whose first frame falls in the run's window (from its POST
to its end). Its loss is `measure.recording_loss_s` over that window, from its first
recorded frame to the run's end, with the camera's silences (no part reached the page)
and the injected perception stalls excused; a run whose recording cannot be read, or
that has none, lost all of its time.
"""

from __future__ import annotations

from pathlib import Path

from benchmarks.reliability_parts import measure
from benchmarks.reliability_parts.soak import Run
from camservo.errors import CamservoError
from camservo.io.recording import Recording


def read_stamps(folder: Path) -> tuple[list[float] | None, str | None, int | None]:
    """(frame times, the error, messages salvaged) of one recording."""
    try:
        with Recording(folder) as rec:
            return [float(t) for t in rec.times_s], None, rec.recovered_messages
    except CamservoError as err:
        return None, str(err), None


def recording_losses(
    deploy: Path,
    runs: list[Run],
    delivered_s: list[float],
    stalls: list[tuple[float, float]],
    tolerance_s: float,
) -> list[dict]:
    found = {f: read_stamps(f) for f in sorted((deploy / "follow").glob("recording*"))}
    out = []
    for k, run in enumerate(runs):
        end = run.ended_s if run.ended_s is not None else run.posted_s
        mine = [(f, s) for f, s in found.items() if s[0] and run.posted_s <= s[0][0] <= end]
        row: dict = {"run": k + 1, "state": run.state, "message": run.message[:200]}
        row["wall_s"] = round(end - run.posted_s, 2)
        if not mine:
            unread = [str(f.name) for f, s in found.items() if s[0] is None]
            row.update(recording=None, frames=0, loss_s=row["wall_s"], unreadable=unread)
            out.append(row)
            continue
        folder, (stamps, _, salvaged) = mine[0]
        start = stamps[0]
        excused = measure.silences(delivered_s, start, end, tolerance_s) + list(stalls)
        loss = measure.recording_loss_s(stamps, start, end, excused, tolerance_s)
        row.update(recording=folder.name, frames=len(stamps), salvaged_messages=salvaged)
        row.update(span_s=round(stamps[-1] - start, 2), loss_s=round(loss, 3))
        out.append(row)
    return out
