"""`OrientationEstimator`: the robot's image heading and a confidence, from a frame and a box.

Two backends give the same answer: PyTorch (the training checkpoint) and ONNX Runtime
(its export, faster on a CPU). Both see the same crops (camservo.orient.crops).
"""

from __future__ import annotations

import abc
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from camservo.errors import CamservoError
from camservo.onnx import cpu_session
from camservo.orient.config import OrientNetConfig
from camservo.orient.crops import square_crop, to_network_input
from camservo.types import Box, Frame

if TYPE_CHECKING:  # torch only where a checkpoint is loaded; ONNX needs none of it
    from camservo.orient.model import OrientationNet


class OrientationEstimator(abc.ABC):
    def __init__(self, net_cfg: OrientNetConfig) -> None:
        self.net_cfg = net_cfg

    @abc.abstractmethod
    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3, S, S) normalised input to (phi (N,), confidence (N,))."""

    def estimate_batch(self, frame: Frame, boxes: list[Box]) -> list[tuple[float, float]]:
        if not boxes:
            return []
        crops = np.stack(
            [
                square_crop(frame.image_bgr, b, self.net_cfg.margin, self.net_cfg.crop_px)
                for b in boxes
            ]
        )
        phi, conf = self._phi_conf(to_network_input(crops))
        return [(float(p), float(c)) for p, c in zip(phi, conf, strict=True)]

    def estimate(self, frame: Frame, box: Box) -> tuple[float, float]:
        """(phi in [0, 2 pi), confidence in [0, 1]) of the robot in box."""
        return self.estimate_batch(frame, [box])[0]


def load_checkpoint(path: Path) -> OrientationNet:
    import torch

    from camservo.orient.model import OrientationNet

    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"orientation model {str(path)!r} does not exist")
    try:
        saved = torch.load(path, map_location="cpu", weights_only=True)
        cfg = OrientNetConfig.model_validate({**saved["config"], "pretrained": False})
        net = OrientationNet(cfg)
        net.load_state_dict(saved["state_dict"])
    except Exception as err:
        raise CamservoError(f"orientation model {str(path)!r} cannot be loaded: {err}") from err
    return net.eval()


class TorchOrientationEstimator(OrientationEstimator):
    def __init__(self, checkpoint: Path) -> None:
        self.net = load_checkpoint(checkpoint)
        super().__init__(self.net.cfg)

    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        import torch

        with torch.no_grad():
            phi, conf = self.net.decode(self.net(torch.from_numpy(batch)))
        return phi.numpy(), conf.numpy()


def export_onnx(checkpoint: Path, out: Path) -> Path:
    """Export the network with its decoding, so ONNX gives (phi, confidence) directly."""
    import torch

    net = load_checkpoint(checkpoint)

    class Decoded(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = net

        def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            return self.net.decode(self.net(x))

    size = net.cfg.crop_px
    torch.onnx.export(
        Decoded().eval(),
        (torch.zeros(1, 3, size, size),),
        str(out),
        input_names=["crops"],
        output_names=["phi", "confidence"],
        dynamic_axes={"crops": {0: "n"}, "phi": {0: "n"}, "confidence": {0: "n"}},
        opset_version=17,
        dynamo=False,
    )
    (Path(out).with_suffix(".json")).write_text(net.cfg.model_dump_json())
    return Path(out)


class OnnxOrientationEstimator(OrientationEstimator):
    def __init__(self, path: Path, threads: int = 0) -> None:
        path = Path(path)
        meta = path.with_suffix(".json")
        if path.is_file() and not meta.is_file():
            raise CamservoError(f"orientation model {str(path)!r} has no .json beside it")
        self.session = cpu_session(path, "orientation model", threads)
        super().__init__(OrientNetConfig.model_validate_json(meta.read_text()))

    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        phi, conf = self.session.run(None, {"crops": batch})
        return phi, conf
