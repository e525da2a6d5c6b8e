"""Plots of runs along a taped track, laid out like the paper's Fig. 6."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camservo.plotting import pyplot, save_figure


def plot_runs(
    corners_m: list[tuple[float, float]],
    rows: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
    out_png: Path,
) -> Path:
    """One row per title: the runs' ground tracks over the taped track (left), and their
    cross-track error against time (right). Each run is (t_s, xy_m (N, 2), xte_m)."""
    plt = pyplot()
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 4.2 * len(rows)), squeeze=False)
    track = np.asarray(corners_m)
    for (ax_xy, ax_t), (title, runs) in zip(axes, rows.items(), strict=True):
        for i, (t_s, xy_m, xte_m) in enumerate(runs):
            ax_xy.plot(xy_m[:, 0], xy_m[:, 1], lw=1, label=f"run {i + 1}")
            ax_t.plot(t_s - t_s[0], 100 * xte_m, lw=1)
        ax_xy.plot(track[:, 0], track[:, 1], "k--", lw=1.5, label="taped track")
        ax_xy.set(xlabel="x (m)", ylabel="y (m)", title=title, aspect="equal")
        ax_xy.legend(fontsize=7, loc="best")
        ax_t.set(xlabel="time (s)", ylabel="cross-track error (cm)", title="cross-track error")
        ax_t.grid(alpha=0.3)
    return save_figure(fig, out_png, dpi=90)
