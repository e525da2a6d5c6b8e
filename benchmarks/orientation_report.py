"""Table I's files: the Markdown and CSV tables and the summary of the default model."""

from __future__ import annotations

import csv
from pathlib import Path

from benchmarks.orientation_rows import (
    COUNT_KEYS,
    DATA,
    DEFAULT_MODEL,
    ROW_KEYS,
    all_rows,
    find_row,
)

BARS = {"full_labels_deg": 2.5, "scarce_labels_deg": 6.0, "true_deg": 3.5, "flip_rate": 0.01}
# The paper's Table I: median degrees per room (PAPER_ROOMS), full (top) and scarce (bottom).
PAPER = {
    "full": {
        "Pure Regression": [5.70, 5.70, 8.03, 4.83, 4.83],
        "Avg Pool - 1 FC": [2.77, 2.90, 2.76, 2.16, 2.43],
        "Max Pool - 1 FC": [3.25, 3.36, 3.21, 2.52, 2.78],
        "Avg Pool - 5 FC": [2.87, 3.08, 2.95, 2.77, 2.73],
        "Max Pool - 5 FC": [2.67, 2.57, 3.36, 2.67, 2.74],
    },
    "scarce": {
        "Pure Regression": [11.18, 21.04, 14.02, 11.68, 12.59],
        "Avg Pool - 1 FC": [6.41, 9.84, 9.75, 5.91, 7.60],
        "Max Pool - 1 FC": [7.41, 29.34, 18.11, 5.85, 8.63],
        "Avg Pool - 5 FC": [5.88, 9.40, 11.59, 5.14, 4.94],
        "Max Pool - 5 FC": [5.98, 7.43, 7.98, 4.92, 6.86],
    },
}
PAPER_ROOMS = ["office_1", "workshop", "meeting_room", "empty_room", "office_2"]


def paper_median(data: str, model: str, room: str) -> float | None:
    paper = PAPER.get(data, {}).get(model)
    return paper[PAPER_ROOMS.index(room)] if paper else None


def write_tables(states: dict, prof: dict, suffix: str, command: str, results: Path) -> None:
    rooms, models = prof["rooms"], prof["models"]
    with (results / f"orientation_table{suffix}.csv").open("w", newline="") as f:
        w = csv.writer(f)
        header = [*ROW_KEYS, *COUNT_KEYS, "labelled_frames", "paper_median_deg"]
        w.writerow(["data", "model", "room", *header])
        for room, state in sorted(states.items()):
            for key, r, labelled in all_rows(state):
                data, model = key.split("|")
                paper = paper_median(data, model, room)
                counts = [r.get(k, "") for k in COUNT_KEYS]
                values = [*(r[k] for k in ROW_KEYS), *counts, labelled, paper or ""]
                w.writerow([data, model, room, *values])
    lines = [
        f"Made by `{command}`. Each cell: median error on the test minutes against the "
        "box-to-box labels (the paper's metric) / against the true heading, in degrees; "
        "the 90th percentile against the true heading (p90); "
        "the share of errors above 90 degrees against the true heading; training minutes "
        f"on 2 CPU cores ({prof['timing']}); the paper's median in brackets.",
        "",
    ]
    if prof["minutes"] < 45.0:
        lines[-1:-1] = [
            "",
            f"This profile checks the pipeline: {prof['minutes']:g}-minute wanders and "
            f"{prof['epochs']['full']} epochs, so its errors are not comparable with the "
            "paper's, which come from 45-minute wanders.",
        ]
    for data in DATA:
        lines += [
            f"**{data} data**",
            "",
            "| model | " + " | ".join(rooms) + " |",
            "|---" * (len(rooms) + 1) + "|",
        ]
        for model in models:
            cells = []
            for room in rooms:
                state = states.get(room)
                r = find_row(state, f"{data}|{model}") if state else None
                paper = paper_median(data, model, room)
                p = f" ({paper:.2f})" if paper else ""
                mark = " †" if r and "labelled_frames" in r else ""
                cells.append(
                    f"{r['median_deg_labels']:.2f} / {r['median_deg_true']:.2f}, "
                    f"p90 {r['p90_deg_true']:.1f}, flips {100 * r['flip_rate_true']:.1f} %, "
                    f"{r['train_min']:.1f} min{p}{mark}"
                    if r
                    else f"not run{p}"
                )
            lines.append(f"| {model} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += earlier_recording_notes(states)
    (results / f"orientation_table{suffix}.md").write_text("\n".join(lines))


def earlier_recording_notes(states: dict) -> list[str]:
    """Footnotes for cells (†) trained on an earlier recording of the room's seeded wander."""
    notes = []
    for room, state in states.items():
        for earlier in state.get("earlier_rows", []):
            if not set(earlier["rows"]) - set(state["rows"]):
                continue  # every one of its rows was trained again on this recording
            notes.append(
                f"† {room}: trained and tested on an earlier recording of the room's seeded "
                f"wander, which labelled {earlier['labelled_frames']} frames (this one: "
                f"{state['labelled_frames']}); a cell with † and one without were not "
                "tested on the same frames."
            )
    return [*notes, ""] if notes else []


def meets_bars(rows: dict) -> dict[str, bool] | None:
    full, scarce = rows.get(f"full|{DEFAULT_MODEL}"), rows.get(f"scarce|{DEFAULT_MODEL}")
    if full is None or scarce is None:
        return None
    return {
        "full_labels": full["median_deg_labels"] <= BARS["full_labels_deg"],
        "scarce_labels": scarce["median_deg_labels"] <= BARS["scarce_labels_deg"],
        "full_true": full["median_deg_true"] <= BARS["true_deg"],
        "full_flips": full["flip_rate_true"] < BARS["flip_rate"],
    }


def summary(states: dict, prof: dict, profile: str) -> dict:
    rooms = {}
    for room in prof["rooms"]:
        state = states.get(room)
        if state is None:
            continue
        rows = {f"{d}|{DEFAULT_MODEL}": find_row(state, f"{d}|{DEFAULT_MODEL}") for d in DATA}
        rows = {k: r for k, r in rows.items() if r is not None}
        wander = state["wander"]
        rooms[room] = {
            data: issue_figures(rows.get(f"{data}|{DEFAULT_MODEL}")) for data in DATA
        } | {
            "default_full": rows.get(f"full|{DEFAULT_MODEL}"),
            "default_scarce": rows.get(f"scarce|{DEFAULT_MODEL}"),
            "bars": meets_bars(rows),
            "wander": wander,
            "wander_inside": wander["max_outside_m"] <= wander["robot_size_m"],
            "never_blind_driving": wander["max_blind_driving_s"]
            <= wander["blind_timeout_s"] + 1.0 / 5.0 + 1e-6,
            "wander_wall_s": state.get("wander_wall_s"),
            "labelled_frames": state.get("labelled_frames"),
        }
    wanders = [states[room]["wander"] for room in rooms]
    wander = {
        "max_outside_m": max((w["max_outside_m"] for w in wanders), default=None),
        "max_blind_s": max((w["max_blind_driving_s"] for w in wanders), default=None),
        "minutes": min((w["minutes"] for w in wanders), default=None),  # each room's wander
    }
    return {
        "profile": profile,
        "default_model": DEFAULT_MODEL,
        "bars": BARS,
        "rooms": rooms,
        "wander": wander,
    }


def issue_figures(row: dict | None) -> dict | None:
    """The default model's figures under the keys the results file promises."""
    if row is None:
        return None
    keys = ["median_deg_labels", "median_deg_true", "p90_deg_true", "train_min"]
    return {k: row[k] for k in keys} | {"flip_rate": row["flip_rate_true"]}
