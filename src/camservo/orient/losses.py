"""L = L_C + alpha * L_D (DESIGN.md section 3), and the baselines' losses."""

from __future__ import annotations

import torch
from torch.nn import functional as F  # noqa: N812 - PyTorch's own convention

from camservo.orient.model import TWO_PI, decode


def wrapped_squared_error(phi: torch.Tensor, phi_hat: torch.Tensor) -> torch.Tensor:
    """L_C: min over k in {-1, 0, 1} of (phi + 2 pi k - phi_hat)^2, per sample."""
    d = (
        phi[..., None]
        + TWO_PI * torch.tensor([-1.0, 0.0, 1.0], device=phi.device)
        - phi_hat[..., None]
    )
    return (d * d).min(dim=-1).values


def bin_index(phi: torch.Tensor, n_bins: int) -> torch.Tensor:
    """The bin each angle in [0, 2 pi) falls in (the one-hot target of L_D)."""
    return torch.clamp((torch.remainder(phi, TWO_PI) / (TWO_PI / n_bins)).long(), 0, n_bins - 1)


def orientation_loss(
    head: str, output: torch.Tensor, phi: torch.Tensor, alpha: float
) -> torch.Tensor:
    """The mean training loss of a batch for the given head."""
    phi_hat, _ = decode(head, output)
    if head == "bins":
        l_c = wrapped_squared_error(phi, phi_hat).mean()
        l_d = F.cross_entropy(output, bin_index(phi, output.shape[-1]))
        return l_c + alpha * l_d
    if head == "regression":
        return wrapped_squared_error(phi, phi_hat).mean()
    # sincos: regress the unit vector directly; the angle comes from atan2.
    target = torch.stack([torch.cos(phi), torch.sin(phi)], dim=-1)
    return F.mse_loss(output, target)
