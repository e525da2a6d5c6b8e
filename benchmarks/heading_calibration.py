"""heading_trust's `calibration` part: does the heading's confidence mean what it says?

On a deployment's wander, its test minutes (the split its heading network was trained
with), the network's heading and confidence per labelled frame against the simulator's
true heading (evaluation code: it reads the truth). Issue 26's figures:

- coverage: the share of frames with half of the robot or more in view whose confidence
  is at or above `safety.min_heading_confidence`;
- confident flip rate: the share of those confident headings more than 90 degrees off;
- ECE, the expected calibration error, with confidence read as the probability that the
  heading is within BOUND_DEG of the truth: over 10 equal bins of confidence, the
  frame-weighted mean of |share within the bound - mean confidence|;
- the reliability curve, those bins' mean confidence against their share within the
  bound.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camservo.sim.trials import FLIP_RAD

BOUND_DEG = 15.0  # an error the follower steers through (its k_heading term) without leaving
BINS = 10
HALF_VISIBLE = 0.5


def calibration(root: Path, model_dir: Path) -> dict:
    """The figures of the heading network in model_dir (trained with the settings beside
    it) on the test minutes of the deployment at root."""
    import yaml

    from camservo.control.config import SafetyConfig
    from camservo.deployment import open_deployment
    from camservo.orient.config import OrientTrainConfig
    from camservo.orient.metrics import heading_errors_deg
    from camservo.orient.steps import OrientationLabels
    from camservo.sim.scoring import held_out_estimates

    deploy = open_deployment(root)
    settings = yaml.safe_load((model_dir / "orient_config.yaml").read_text())
    cfg = OrientTrainConfig.model_validate(settings)
    labels = OrientationLabels.load(deploy.orientation_labels)
    t = held_out_estimates(deploy, model_dir / "orientation.pt", cfg, labels)
    err = heading_errors_deg(t.phi_hat_rad, t.true_phi_rad)
    return figures(err, t.confidence, t.visible_fraction, SafetyConfig().min_heading_confidence)


def figures(err_deg: np.ndarray, conf: np.ndarray, visible: np.ndarray, min_conf: float) -> dict:
    seen = visible >= HALF_VISIBLE
    confident = seen & (conf >= min_conf)
    within = err_deg <= BOUND_DEG
    edges = np.linspace(0.0, 1.0, BINS + 1)
    which = np.clip(np.digitize(conf, edges[1:-1]), 0, BINS - 1)
    curve, ece = [], 0.0
    for b in range(BINS):
        m = which == b
        if not m.any():
            continue
        mean_conf, share = float(conf[m].mean()), float(within[m].mean())
        ece += m.mean() * abs(share - mean_conf)
        curve.append(
            {
                "bin": [round(edges[b], 2), round(edges[b + 1], 2)],
                "frames": int(m.sum()),
                "mean_confidence": round(mean_conf, 4),
                "share_within_bound": round(share, 4),
            }
        )
    flips = err_deg[confident] > np.degrees(FLIP_RAD)
    return {
        "frames": len(err_deg),
        "half_visible_frames": int(seen.sum()),
        "coverage": round(float(confident.sum() / max(seen.sum(), 1)), 4),
        "confident_flip_rate": round(float(flips.mean()) if flips.size else 0.0, 5),
        "confident_flips": int(flips.sum()),
        "ece": round(float(ece), 4),
        "bound_deg": BOUND_DEG,
        "median_deg_true": round(float(np.median(err_deg)), 2),
        "reliability": curve,
    }


def plot_reliability(rooms: dict[str, dict], out_png: Path) -> Path:
    from camservo.plotting import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot([0, 1], [0, 1], "k--", lw=0.8, label="calibrated")
    for room, f in rooms.items():
        x = [b["mean_confidence"] for b in f["reliability"]]
        y = [b["share_within_bound"] for b in f["reliability"]]
        ax.plot(x, y, "o-", ms=4, label=f"{room} (ECE {f['ece']:.3f})")
    ax.set(
        xlabel="confidence (bin mean)",
        ylabel=f"share within {BOUND_DEG:g} deg of the truth",
        xlim=(0, 1),
        ylim=(0, 1.02),
        title="heading confidence: reliability",
    )
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    return save_figure(fig, out_png, dpi=90)
