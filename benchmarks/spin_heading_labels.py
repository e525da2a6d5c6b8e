"""Heading labels from the spins, measured against the truth before anything trains on them.

A spin is the robot at every heading at one place. Between its first and last drawn
frame it turns whole turns (the turn model's time per radian for that spin, s_per_rad);
at a uniform rate its ground heading at frame time t is theta0 + (t - t_first) /
s_per_rad. At one place the camera maps ground directions to image directions linearly
(the homography's Jacobian there), so the image heading is the angle of
M (cos theta, sin theta) for some 2x2 M, which takes in theta0 too. M is fitted per
spin, robustly, to the deployment's heading network's readings of the spin frames; the
fitted curve is the label. The same fit to the true headings shows how far the model
itself holds.

    .venv/bin/python -m benchmarks.spin_heading_labels runs/demo-a runs/demo-b

Each folder is a simulated deployment with spins and a trained heading network
(`camservo demo` makes one); without folders, orientation's rooms for the profile.
Writes benchmarks/results/spin_heading_labels.json (--out).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from benchmarks.common import score_deployments
from camservo.config import load_json
from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.orient.estimator import OnnxOrientationEstimator
from camservo.orient.metrics import heading_errors_deg
from camservo.spin.schema import SpinAnnotations, SpinLabels
from camservo.types import Box
from camservo.wander.step import load_rotation


def _angles(m: np.ndarray, theta: np.ndarray) -> np.ndarray:
    q = np.stack([np.cos(theta), np.sin(theta)], 1) @ m.reshape(2, 2).T
    return np.arctan2(q[:, 1], q[:, 0]) % (2 * np.pi)


def fit_spin(theta: np.ndarray, phi_rad: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """The image headings of the best linear map of the spin's ground headings theta."""
    u = np.stack([np.cos(theta), np.sin(theta)], 1)
    v = np.stack([np.cos(phi_rad), np.sin(phi_rad)], 1)
    # M u parallel to v: v0 (M u)_1 - v1 (M u)_0 = 0, linear in M's entries
    rows = np.stack([-v[:, 1] * u[:, 0], -v[:, 1] * u[:, 1], v[:, 0] * u[:, 0], v[:, 0] * u[:, 1]])
    m = np.linalg.svd(rows.T * weight[:, None])[2][-1]
    if np.median(np.sum((u @ m.reshape(2, 2).T) * v, 1)) < 0:
        m = -m

    def residual(p: np.ndarray) -> np.ndarray:
        d = _angles(p, theta) - phi_rad
        return ((d + np.pi) % (2 * np.pi) - np.pi) * np.sqrt(weight)

    fitted = least_squares(residual, m, loss="soft_l1", f_scale=np.radians(5.0))
    return _angles(fitted.x, theta)


def score(folder: Path, model: str) -> dict:
    deploy = open_deployment(folder)
    # each spin's own time per radian: its frames between the drawn ones turned whole turns
    s_per_rad = load_rotation(deploy).per_spin_s_per_rad
    annotations = load_json(deploy.spin_annotations, SpinAnnotations, "annotations")
    labels = load_json(deploy.spin_labels, SpinLabels, "labels")
    net = OnnxOrientationEstimator(deploy.orient_dir / model / "orientation.onnx")
    spins = []
    with Recording(deploy.spin_recording) as rec:
        times_s, truths = rec.times_s, rec.truths()
        for k, spin in enumerate(annotations.spins):
            frames = [f for f in labels.frames if f.spin == k]
            idx = np.array([f.frame for f in frames])
            read = [net.estimate(rec.frame(f.frame), Box.from_xyxy(f.box_xyxy_px)) for f in frames]
            phi_hat, conf = (np.array(x) for x in zip(*read, strict=True))
            theta = (times_s[idx] - times_s[spin.first_frame]) / s_per_rad[k]
            true_phi = np.array([truths[i].phi_image_rad for i in idx])
            label = fit_spin(theta, phi_hat, np.maximum(conf, 0.05))
            on_truth = fit_spin(theta, true_phi, np.ones(len(idx)))
            spins.append(
                {
                    "frames": len(idx),
                    "network_median_deg": float(np.median(heading_errors_deg(phi_hat, true_phi))),
                    "label_median_deg": float(np.median(heading_errors_deg(label, true_phi))),
                    "model_on_truth_median_deg": float(
                        np.median(heading_errors_deg(on_truth, true_phi))
                    ),
                    "model_on_truth_max_deg": float(heading_errors_deg(on_truth, true_phi).max()),
                }
            )
    return {"spins": spins}


def report(folder: Path, row: dict) -> str:
    return "\n".join(
        f"{folder} spin {k}: " + ", ".join(f"{key} {value:.2f}" for key, value in spin.items())
        for k, spin in enumerate(row["spins"])
    )


def main(argv: list[str] | None = None) -> int:
    return score_deployments(argv, __doc__, "spin_heading_labels", score, report)


if __name__ == "__main__":
    raise SystemExit(main())
