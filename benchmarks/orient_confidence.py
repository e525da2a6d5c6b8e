"""How the orientation network's confidence and the box size relate to its error.

    .venv/bin/python -m benchmarks.orient_confidence [--rooms workshop]  # others kept

For a model that benchmarks/orientation.py trained on each room's full data (the default
model, in the quick profile Avg Pool - 1 FC, unless --model names another row),
on the test minutes:
- median error against the box-to-box labels and flip share per confidence band (the
  mean resultant length of the bins), which is what the safety's min_heading_confidence
  is chosen from;
- per band of box size (the longer side), the network's and the labels' errors against
  the true heading, which shows where the errors come from;
- per band of the robot's visible fraction (the simulator's truth: how much of its
  silhouette the room's people and furniture leave in view), the same, which shows how
  many errors come from frames where the robot is hidden;
- the errors against the true heading of the headings the path follower acts on: those
  at or over safety.min_heading_confidence (below it the loop holds, then stops).
Writes benchmarks/results/orient_confidence.json, and for the rooms in --sheets a sheet of
the worst test crops, results/orient_worst_ROOM.png: the true heading in green, the
network's in red, the label in blue.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_rooms, read_json, results_file
from benchmarks.orientation import (
    MODELS,
    PROFILES,
    checkpoint_of,
    model_config,
)
from camservo.control.config import SafetyConfig
from camservo.deployment import open_deployment
from camservo.orient.metrics import heading_errors_deg
from camservo.orient.steps import OrientationLabels
from camservo.sim.scoring import held_out_estimates

BANDS = [(0.0, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 1.01)]
COLOURS = ("green", "red", "blue")  # truth, network, label on the worst-crops sheet
SIZE_BANDS_PX = [(0, 35), (35, 50), (50, 65), (65, 1000)]
VISIBLE_BANDS = [(0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.01)]


def band_stats(m: np.ndarray, err_deg: np.ndarray, prefix: str = "", suffix: str = "") -> dict:
    """Median error and flip share of the frames in band m (None for an empty band)."""
    return {
        f"{prefix}median_deg{suffix}": float(np.median(err_deg[m])) if m.any() else None,
        f"{prefix}flip_rate{suffix}": float((err_deg[m] > 90).mean()) if m.any() else None,
    }


def worst_sheet(crops_bgr, err_deg, headings: dict[str, np.ndarray], sizes_px, path: Path) -> None:
    """The worst-estimated crops, each with its headings drawn as arrows from the centre."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, cols = 3, 6
    fig, axes = plt.subplots(rows, cols, figsize=(2 * cols, 2.2 * rows))
    centre = crops_bgr.shape[1] / 2
    for ax, k in zip(axes.flat, np.argsort(-err_deg)[: rows * cols], strict=False):
        ax.imshow(crops_bgr[k][..., ::-1])
        for colour, phi in zip(COLOURS, headings.values(), strict=True):
            du, dv = 0.4 * centre * np.cos(phi[k]), -0.4 * centre * np.sin(phi[k])
            ax.arrow(centre, centre, du, dv, color=colour, width=1.2, head_width=5)
        ax.set_title(f"{err_deg[k]:.0f} deg off, {sizes_px[k]:.0f} px", fontsize=8)
        ax.set_axis_off()
    fig.suptitle(", ".join(f"{name} {c}" for name, c in zip(headings, COLOURS, strict=True)))
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)


def room_bands(root: Path, model: str, profile: str, sheet: Path | None = None) -> dict:
    deploy = open_deployment(root)
    cfg = model_config(PROFILES[profile], model, "full", 0)
    labels = OrientationLabels.load(deploy.orientation_labels)
    t = held_out_estimates(deploy, checkpoint_of(deploy, "full", model), cfg, labels)
    phi_hat, conf, true_phi = t.phi_hat_rad, t.confidence, t.true_phi_rad
    err = heading_errors_deg(phi_hat, t.label_phi_rad)
    err_true = heading_errors_deg(phi_hat, true_phi)
    label_err_true = heading_errors_deg(t.label_phi_rad, true_phi)
    boxes = t.boxes_xyxy_px
    size_px = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    if sheet is not None:
        headings = {"truth": true_phi, "network": phi_hat, "label": t.label_phi_rad}
        worst_sheet(t.crops_bgr, err_true, headings, size_px, sheet)

    def vs_truth(m: np.ndarray) -> dict:
        return (
            {"share": float(m.mean()), "frames": int(m.sum())}
            | band_stats(m, err_true, suffix="_true")
            | band_stats(m, label_err_true, prefix="label_", suffix="_true")
        )

    by_size = {
        f"{lo}-{hi}px": vs_truth((size_px >= lo) & (size_px < hi)) for lo, hi in SIZE_BANDS_PX
    }
    vis = t.visible_fraction
    by_visible = {
        f"{lo:g}-{min(hi, 1.0):g}": vs_truth((vis >= lo) & (vis < hi)) for lo, hi in VISIBLE_BANDS
    }
    out = {}
    for lo, hi in BANDS:
        m = (conf >= lo) & (conf < hi)
        out[f"{lo:g}-{min(hi, 1.0):g}"] = {"share": float(m.mean())} | band_stats(m, err)
    threshold = SafetyConfig().min_heading_confidence
    used = conf >= threshold
    acted_on = (
        {"min_heading_confidence": threshold, "share": float(used.mean())}
        | band_stats(used, err_true, suffix="_true")
        | band_stats(used, err, suffix="_labels")
    )
    everything = band_stats(np.ones_like(used), err_true, suffix="_true")
    return {
        "confidence": out,
        "box_size": by_size,
        "visible_fraction": by_visible,
        "acted_on": acted_on,
        "all": everything,
        # which recording: a rerecorded wander labels another number of frames
        "labelled_frames": int(labels.labelled.size),
        "test_frames": len(phi_hat),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument(
        "--orient-work", "--work", type=Path, help="default: runs/bench_orient/PROFILE"
    )
    parser.add_argument("--rooms", nargs="+", help="default: the profile's")
    parser.add_argument("--model", choices=list(MODELS), help="default: the profile's analysed")
    parser.add_argument("--sheets", nargs="*", help="rooms to draw (default: workshop; tiny: all)")
    args = parser.parse_args(argv)
    args.rooms = args.rooms or PROFILES[args.profile]["rooms"]
    args.model = args.model or PROFILES[args.profile]["analysed_model"]
    if args.sheets is None:
        args.sheets = args.rooms if args.profile == "tiny" else ["workshop"]
    path = results_file(args, "orient_confidence")
    old = read_json(path)
    # a run on some rooms keeps the other rooms' figures for the same model
    rooms = old.get("rooms", {}) if old.get("model") == args.model else {}
    for room, root in zip(args.rooms, orient_rooms(args, args.rooms), strict=True):
        sheet = results_file(args, f"orient_worst_{room}", ".png") if room in args.sheets else None
        rooms[room] = room_bands(root, args.model, args.profile, sheet)
    result = {
        "command": f"python -m benchmarks.orient_confidence --model {args.model!r} --rooms ...",
        "model": args.model,
        "rooms": rooms,
    }
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
