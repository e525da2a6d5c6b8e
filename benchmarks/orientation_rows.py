"""Table I's row cache: each room's rows.json, and the rows the results files keep.

Each row is one model trained on one room's data ("full|Avg Pool - 1 FC"). A work folder
does not outlive its machine; the committed results do, so a room whose folder is gone
takes its rows back from them, and a rerun keeps them while its new recording labels the
same number of frames (the lockstep wander is seeded).
"""

from __future__ import annotations

import csv
import fcntl
import json
from pathlib import Path

from benchmarks.common import RESULTS, suffix_of

DEFAULT_MODEL = "Avg Pool - 1 FC, mirrored"  # the shipped OrientTrainConfig
FROZEN_MODEL = "Avg Pool - 1 FC, mirrored, frozen blocks"  # the fast option
CHECKED_MODEL = "Avg Pool - 1 FC, mirrored, size-checked labels"  # labels of its own
DATA = ("full", "scarce")
ROW_KEYS = [
    "median_deg_labels",
    "p90_deg_labels",
    "flip_rate_labels",
    "median_deg_true",
    "p90_deg_true",
    "flip_rate_true",
    "train_min",
]
COUNT_KEYS = ["train_frames", "test_frames", "best_epoch"]


def room_state(path: Path, room: str, profile: str, results: Path = RESULTS) -> dict:
    """The room's cached state; where the work folder lost it, the results files' rows."""
    if path.exists():
        return json.loads(path.read_text())
    return committed_state(room, profile, results) or {"rows": {}}


def committed_state(room: str, profile: str, results: Path = RESULTS) -> dict | None:
    """The room's rows and wander figures as the results files last gave them.

    Work folders do not outlive a machine; the results do. A rerun keeps these rows only
    while its labels count the same frames (set_aside_other_recordings_rows).
    """
    summary_path = results / f"orientation{suffix_of(profile)}.json"
    table_path = results / f"orientation_table{suffix_of(profile)}.csv"
    if not summary_path.exists() or not table_path.exists():
        return None
    written = json.loads(summary_path.read_text())
    room_summary = written.get("rooms", {}).get(room)
    if room_summary is None:
        return None
    # the default the summary was written for: an older file's may not be today's
    default_model = written.get("default_model", DEFAULT_MODEL)
    labelled = room_summary["labelled_frames"]
    by_recording: dict[int, dict] = {}  # labelled frames -> rows trained on that recording
    with table_path.open(newline="") as f:
        for r in csv.DictReader(f):
            if r["room"] != room:
                continue
            n = int(r["labelled_frames"]) if r.get("labelled_frames") else labelled
            row = {k: float(r[k]) for k in ROW_KEYS} | {
                k: int(r[k]) for k in COUNT_KEYS if r.get(k)
            }
            by_recording.setdefault(n, {})[f"{r['data']}|{r['model']}"] = row
    for data in DATA:  # the summary keeps the default rows whole
        row = dict(room_summary.get(f"default_{data}") or {})
        if row:
            n = row.pop("labelled_frames", labelled)
            by_recording.setdefault(n, {})[f"{data}|{default_model}"] = row
    earlier = [{"labelled_frames": n, "rows": rows} for n, rows in by_recording.items()]
    keys = ("wander", "wander_wall_s", "labelled_frames")
    return {
        "rows": by_recording.get(labelled, {}),
        "earlier_rows": [e for e in earlier if e["labelled_frames"] != labelled],
        "from_results": True,
    } | {k: room_summary[k] for k in keys}


def find_row(state: dict, key: str) -> dict | None:
    """The row trained on this recording, else on the latest earlier one that has it.

    A row from an earlier recording carries that recording's labelled_frames.
    """
    if key in state["rows"]:
        return state["rows"][key]
    for earlier in reversed(state.get("earlier_rows", [])):
        if key in earlier["rows"]:
            return earlier["rows"][key] | {"labelled_frames": earlier["labelled_frames"]}
    return None


def all_rows(state: dict) -> list[tuple[str, dict, int]]:
    """Every row of the room, this recording's and earlier ones', with its labelled frames."""
    rows = [(k, r, state["labelled_frames"]) for k, r in sorted(state["rows"].items())]
    for earlier in state.get("earlier_rows", []):
        n = earlier["labelled_frames"]
        rows += [(k, r, n) for k, r in sorted(earlier["rows"].items())]
    return rows


def set_aside_other_recordings_rows(state: dict, labelled_frames: int, room: str) -> None:
    """Rows trained on another recording (or other labels) are not this table's: keep them apart.

    The labelled-frame count stands for the recording: a lockstep rerun with the same
    detector and label settings counts the same frames.
    """
    before = state.get("labelled_frames")
    if before is not None and before != labelled_frames and state["rows"]:
        print(
            f"{room}: {labelled_frames} labelled frames, not {before}: its "
            f"{len(state['rows'])} earlier rows are kept under 'earlier_rows', not shown",
            flush=True,
        )
        state.setdefault("earlier_rows", []).append(
            {"labelled_frames": before, "rows": state["rows"]}
        )
        state["rows"] = {}
    state["labelled_frames"] = labelled_frames


def save_state(path: Path, state: dict) -> dict:
    """Write a room's state, keeping rows that another process (--data) wrote meanwhile."""
    with path.with_name(path.name + ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # read, merge and write as one step
        on_disk = json.loads(path.read_text()) if path.exists() else {}
        if on_disk.get("labelled_frames") == state.get("labelled_frames"):
            state["rows"] = on_disk.get("rows", {}) | state["rows"]
        partial = path.with_name(path.name + ".partial")
        partial.write_text(json.dumps(state, indent=1))
        partial.replace(path)
    return state
