"""Heading error statistics: the paper's median, and p90 and the front/back flip share."""

from __future__ import annotations

import numpy as np

from camservo.angles import angle_diff


def heading_errors_deg(phi_hat_rad: np.ndarray, phi_rad: np.ndarray) -> np.ndarray:
    return np.abs(np.degrees(np.asarray(angle_diff(phi_hat_rad, phi_rad))))


def error_summary(phi_hat_rad: np.ndarray, phi_rad: np.ndarray) -> dict[str, float]:
    err = heading_errors_deg(phi_hat_rad, phi_rad)
    if err.size == 0:
        return {
            "median_deg": float("nan"),
            "p90_deg": float("nan"),
            "flip_rate": float("nan"),
            "n": 0,
        }
    return {
        "median_deg": float(np.median(err)),
        "p90_deg": float(np.percentile(err, 90)),
        "flip_rate": float(np.mean(err > 90.0)),
        "n": int(err.size),
    }
