"""The orientation network: EfficientNet features, pooling, fully connected head.

Three heads share the backbone and pooling. `bins` (the paper's): logits over n bins of
the circle, turned into an angle by the differentiable circular expectation, whose mean
resultant length is a free confidence. `regression` (the paper's baseline): one scalar
through tanh, scaled to (-pi, pi). `sincos` (a baseline the paper lacks): a 2-vector read
as (cos, sin). Each head's output goes through `decode` to (phi in [0, 2pi), confidence).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from camservo.efficientnet import lite0
from camservo.orient.config import OrientNetConfig

TWO_PI = 2.0 * math.pi


def bin_centres(n_bins: int) -> torch.Tensor:
    """Bin i is centred at (i + 0.5) * 2 pi / n."""
    return (torch.arange(n_bins, dtype=torch.float32) + 0.5) * (TWO_PI / n_bins)


def circular_expectation(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(phi in [0, 2 pi), mean resultant length in [0, 1]) of softmax(logits) over the bins."""
    p = torch.softmax(logits, dim=-1)
    centres = bin_centres(logits.shape[-1]).to(logits)
    s = (p * torch.sin(centres)).sum(-1)
    c = (p * torch.cos(centres)).sum(-1)
    return torch.remainder(torch.atan2(s, c), TWO_PI), torch.sqrt(s * s + c * c + 1e-12)


def _backbone(cfg: OrientNetConfig) -> tuple[nn.Module, int]:
    """The feature extractor and its channel count."""
    if cfg.backbone == "efficientnet_lite0":
        return _LiteFeatures(lite0(cfg.pretrained)), 1280
    from torchvision.models import efficientnet_b0

    # Offline its ImageNet weights cannot be fetched: B0 starts from random weights.
    return efficientnet_b0(weights=None).features, 1280


class _LiteFeatures(nn.Module):
    """Lite0's features, split after any of its blocks: a frozen prefix can then be run
    once per crop and cached while the rest trains (camservo.orient.features)."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    @property
    def n_blocks(self) -> int:
        return len(self.net._blocks)

    def prefix(self, x: torch.Tensor, n_blocks: int) -> torch.Tensor:
        """The stem and the first n_blocks blocks."""
        net = self.net
        x = net._swish(net._bn0(net._conv_stem(x)))
        for block in net._blocks[:n_blocks]:
            x = block(x)  # the prefix only ever runs frozen: no drop connect
        return x

    def suffix(self, x: torch.Tensor, n_blocks: int) -> torch.Tensor:
        """The blocks after the first n_blocks and the head convolution."""
        net = self.net
        rate = net._global_params.drop_connect_rate or 0.0
        for idx in range(n_blocks, self.n_blocks):
            # The library's own schedule: the drop rate grows with the block's depth.
            x = net._blocks[idx](x, drop_connect_rate=rate * idx / self.n_blocks)
        return net._swish(net._bn1(net._conv_head(x)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net.extract_features(x)


def _head(cfg: OrientNetConfig, channels: int) -> nn.Module:
    out = {"bins": cfg.n_bins, "regression": 1, "sincos": 2}[cfg.head]
    if cfg.fc_layers == 1:
        return nn.Linear(channels, out)
    layers: list[nn.Module] = []
    width = channels
    for _ in range(4):
        layers += [nn.Linear(width, cfg.hidden), nn.ReLU(inplace=True)]
        width = cfg.hidden
    layers.append(nn.Linear(width, out))
    return nn.Sequential(*layers)


class OrientationNet(nn.Module):
    def __init__(self, cfg: OrientNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.features, channels = _backbone(cfg)
        self.pool = nn.AdaptiveAvgPool2d(1) if cfg.pooling == "avg" else nn.AdaptiveMaxPool2d(1)
        self.head = _head(cfg, channels)

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:
        return torch.flatten(self.pool(self.features(x)), 1)

    def forward_head(self, features: torch.Tensor) -> torch.Tensor:
        return self.head(features)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_head(self.forward_features(x))

    def heading(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(phi in [0, 2 pi), confidence in [0, 1]) of each crop: what the deployment reads.

        With cfg.mirror_average the mirrored crop is read too and its heading mirrored back
        (pi - phi). The two are averaged as vectors of their confidence's length: for the
        bins this is the circular expectation of the two distributions' mean, so a bias
        that mirrors with the picture cancels and two readings that disagree come out
        unsure.
        """
        if not self.cfg.mirror_average:
            return self.decode(self(x))
        phi, conf = self.decode(self(torch.cat([x, x.flip(-1)])))
        # rows: the crops, their mirrors (a reshape the ONNX export keeps dynamic in N)
        s, c = (conf * torch.sin(phi)).reshape(2, -1), (conf * torch.cos(phi)).reshape(2, -1)
        s_mean, c_mean = (s[0] + s[1]) / 2, (c[0] - c[1]) / 2  # cos(pi - a) = -cos(a)
        phi_mean = torch.remainder(torch.atan2(s_mean, c_mean), TWO_PI)
        return phi_mean, torch.clamp(torch.sqrt(s_mean**2 + c_mean**2 + 1e-12), max=1.0)

    def forward_after(self, features: torch.Tensor, frozen_blocks: int) -> torch.Tensor:
        """The output from the prefix's features: what `frozen_prefix(frozen_blocks)` gave."""
        maps = self._split().suffix(features, frozen_blocks)
        return self.forward_head(torch.flatten(self.pool(maps), 1))

    def frozen_prefix(self, frozen_blocks: int) -> nn.Module:
        """The stem and the first frozen_blocks blocks, as a module of its own (for export)."""
        return _Prefix(self._split(), frozen_blocks)

    def suffix_parameters(self, frozen_blocks: int) -> list[nn.Parameter]:
        """Everything that trains when the first frozen_blocks blocks are frozen."""
        net = self._split().net
        trained = [*net._blocks[frozen_blocks:], net._conv_head, net._bn1, self.head]
        return [p for module in trained for p in module.parameters()]

    def _split(self) -> _LiteFeatures:
        if not isinstance(self.features, _LiteFeatures):
            raise ValueError(f"the {self.cfg.backbone} backbone cannot be split")
        return self.features

    def decode(self, output: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return decode(self.cfg.head, output)


class _Prefix(nn.Module):
    def __init__(self, features: _LiteFeatures, n_blocks: int) -> None:
        super().__init__()
        self.features = features
        self.n_blocks = n_blocks

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features.prefix(x, self.n_blocks)


def decode(head: str, output: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """A head's raw output to (phi in [0, 2 pi), confidence in [0, 1])."""
    if head == "bins":
        return circular_expectation(output)
    if head == "regression":
        phi = torch.tanh(output[..., 0]) * math.pi
        return torch.remainder(phi, TWO_PI), torch.ones_like(phi)
    c, s = output[..., 0], output[..., 1]
    norm = torch.sqrt(c * c + s * s + 1e-12)
    return torch.remainder(torch.atan2(s, c), TWO_PI), torch.clamp(norm, max=1.0)
