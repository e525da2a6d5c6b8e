"""Plots of finished steps, for the GUI's results panel (PNG files in the deployment)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from camservo.plotting import pyplot, save_figure


def plot_loop_run(
    trace: np.ndarray,
    image_wh: tuple[int, int],
    title: str,
    out_png: Path,
    path_px: list[tuple[float, float]] | None = None,
    fence_px: list[tuple[float, float]] | None = None,
) -> Path:
    """A run in the picture (left: the robot's point over the path or fence) and in time
    (right: commanded speed and turn rate, heading confidence).

    trace: (N, 6) of t_s, u_px, v_px (NaN when not seen), v_mps, omega_radps, confidence.
    """
    plt = pyplot()
    fig, (ax_im, ax_t) = plt.subplots(1, 2, figsize=(10, 3.8))
    w, h = image_wh
    if fence_px:
        ring = np.array([*fence_px, fence_px[0]])
        ax_im.plot(ring[:, 0], ring[:, 1], color="tab:orange", lw=1.5, label="geofence")
    if path_px:
        p = np.array(path_px)
        ax_im.plot(p[:, 0], p[:, 1], "k--", lw=1.5, label="path")
    if len(trace):
        ax_im.plot(trace[:, 1], trace[:, 2], color="tab:blue", lw=1, label="robot (seen)")
        t = trace[:, 0] - trace[0, 0]
        ax_t.plot(t, trace[:, 3], label="v (m/s)")
        ax_t.plot(t, trace[:, 4], label="omega (rad/s)")
        if np.isfinite(trace[:, 5]).any():
            ax_t.plot(t, trace[:, 5], label="heading confidence", alpha=0.7)
    ax_im.set(xlim=(0, w), ylim=(h, 0), aspect="equal", title=title, xlabel="u (px)")
    ax_im.set_ylabel("v (px)")
    ax_im.legend(fontsize=7, loc="best")
    ax_t.set(xlabel="time (s)", title="commands")
    ax_t.grid(alpha=0.3)
    ax_t.legend(fontsize=7, loc="best")
    return save_figure(fig, out_png, dpi=80)


def plot_detector_training(results_csv: Path, out_png: Path) -> Path | None:
    """mAP50 and the box loss per epoch, from Ultralytics' results.csv; None without it."""
    if not Path(results_csv).is_file():
        return None
    with Path(results_csv).open() as f:
        rows = [{k.strip(): v for k, v in r.items()} for r in csv.DictReader(f)]
    if not rows:
        return None
    plt = pyplot()
    epoch = [float(r["epoch"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(epoch, [float(r["metrics/mAP50(B)"]) for r in rows], label="val mAP50")
    ax2 = ax.twinx()
    ax2.plot(epoch, [float(r["train/box_loss"]) for r in rows], color="tab:red", label="box loss")
    ax.set(xlabel="epoch", ylabel="mAP50", title="detector training", ylim=(0, 1.02))
    ax2.set_ylabel("train box loss")
    ax.grid(alpha=0.3)
    fig.legend(fontsize=7, loc="lower right")
    return save_figure(fig, out_png, dpi=80)
