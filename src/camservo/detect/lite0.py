"""EfficientNet-Lite0's ImageNet features as a YOLO backbone (`detector.model: lite0`).

Offline there are no COCO weights to start a detector from, but Lite0's ImageNet weights
come with a wheel (the heading network starts from them too). Ultralytics builds a model
from a yaml whose `TorchVision` layer asks torchvision's model registry for a network by
name; camservo registers Lite0's stem and blocks there, cut into four stages (strides 4,
8, 16 and 32) whose outputs the yaml's `Index` layers hand to a YOLOv8n neck and head.
The neck and head start from random weights, the backbone from ImageNet's.
"""

from __future__ import annotations

from pathlib import Path

from torch import nn

from camservo.efficientnet import lite0

LITE0_MODEL = "lite0"
LITE0_YAML = Path(__file__).parent / "assets" / "lite0_yolov8n.yaml"
REGISTRY_NAME = "camservo_lite0"  # the name the yaml's TorchVision layer asks for
# Lite0's 16 blocks by the stride of their output: 4, 8, 16, 32 (channels 24, 40, 112, 320).
STAGE_BLOCKS = ((0, 3), (3, 5), (5, 11), (11, 16))


class Lite0Stage(nn.Module):
    """Some of Lite0's blocks; the first stage also scales YOLO's [0, 1] pixels to the
    [-1, 1] Lite0 learned on and runs the stem."""

    def __init__(self, blocks: list[nn.Module], stem: nn.Module | None = None) -> None:
        super().__init__()
        self.stem = stem
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x):
        if self.stem is not None:
            x = self.stem(x * 2.0 - 1.0)
        for block in self.blocks:
            x = block(x)
        return x


def lite0_stages(weights: str | None = "imagenet", **_: object) -> nn.Sequential:
    """Lite0 as four stages; weights "imagenet" loads them from the wheel, else random."""
    net = lite0(weights == "imagenet")
    stem = nn.Sequential(net._conv_stem, net._bn0, nn.ReLU6(inplace=True))
    return nn.Sequential(
        *(
            Lite0Stage([net._blocks[i] for i in range(a, b)], stem if k == 0 else None)
            for k, (a, b) in enumerate(STAGE_BLOCKS)
        )
    )


def register() -> None:
    """Make the yaml's backbone buildable: Ultralytics builds it again from the yaml each
    time it trains on from saved weights."""
    import torchvision.models

    if REGISTRY_NAME in torchvision.models.list_models():
        return
    # torchvision's own models register through this decorator; it is not re-exported.
    from torchvision.models._api import register_model

    register_model(REGISTRY_NAME)(lite0_stages)
