"""`OrientationEstimator`: the robot's image heading and a confidence, from a frame and a box.

Two backends give the same answer: PyTorch (the training checkpoint) and ONNX Runtime
(its export, faster on a CPU). Both see the same crops (camservo.orient.crops), made as
the model's metadata says (camservo.onnx.HeadingModelMeta: crop size and margin, colour
order, normalisation); the export writes that metadata into the ONNX file.
"""

from __future__ import annotations

import abc
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from camservo.errors import CamservoError
from camservo.io.base import RECORDING_JPEG_QUALITY
from camservo.onnx import (
    HeadingModelMeta,
    check_input,
    cpu_session,
    quiet_torch_export,
    session_metadata,
    write_metadata,
)
from camservo.orient.config import OrientNetConfig
from camservo.orient.crops import (
    IMAGENET_MEAN_RGB,
    IMAGENET_STD_RGB,
    jpeg_square_crop,
    square_crop,
)
from camservo.types import Box, Frame

if TYPE_CHECKING:  # torch only where a checkpoint is loaded; ONNX needs none of it
    from camservo.orient.model import OrientationNet


def heading_meta(cfg: OrientNetConfig) -> HeadingModelMeta:
    """What a network of cfg needs from its input: what its export writes into the file."""
    return HeadingModelMeta(
        input_hw=(cfg.crop_px, cfg.crop_px),
        crop_margin=cfg.margin,
        mean=tuple(float(x) for x in IMAGENET_MEAN_RGB),
        std=tuple(float(x) for x in IMAGENET_STD_RGB),
        network_head=cfg.head,
        n_bins=cfg.n_bins if cfg.head == "bins" else None,
        mirror_average=cfg.mirror_average,
        trained_on_jpeg_quality=RECORDING_JPEG_QUALITY,
    )


def normalise(crops_bgr: np.ndarray, meta: HeadingModelMeta) -> np.ndarray:
    """(N, H, W, 3) uint8 BGR crops to the network's (N, 3, H, W) float32 input."""
    pixels = crops_bgr[..., ::-1] if meta.colour_order == "RGB" else crops_bgr
    mean = np.asarray(meta.mean, np.float32)
    std = np.asarray(meta.std, np.float32)
    x = (pixels.astype(np.float32) * np.float32(meta.pixel_scale) - mean) / std
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


class OrientationEstimator(abc.ABC):
    def __init__(self, meta: HeadingModelMeta) -> None:
        self.meta = meta

    @abc.abstractmethod
    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3, S, S) normalised input to (phi (N,), confidence (N,))."""

    def crops(self, frame: Frame, boxes: list[Box]) -> np.ndarray:
        """(N, S, S, 3) uint8 BGR: what the network sees of each box."""
        size_px = self.meta.input_hw[0]  # HeadingModelMeta's crop is square
        margin, quality = self.meta.crop_margin, self.meta.trained_on_jpeg_quality
        if quality is None:
            return np.stack([square_crop(frame.image_bgr, b, margin, size_px) for b in boxes])
        return np.stack(
            [jpeg_square_crop(frame.image_bgr, b, margin, size_px, quality) for b in boxes]
        )

    def estimate_batch(self, frame: Frame, boxes: list[Box]) -> list[tuple[float, float]]:
        if not boxes:
            return []
        phi, conf = self._phi_conf(normalise(self.crops(frame, boxes), self.meta))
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
        # a checkpoint from before mirror_average read one crop, as it was validated
        config = {"mirror_average": False, **saved["config"], "pretrained": False}
        cfg = OrientNetConfig.model_validate(config)
        net = OrientationNet(cfg)
        net.load_state_dict(saved["state_dict"])
    except Exception as err:
        raise CamservoError(f"orientation model {str(path)!r} cannot be loaded: {err}") from err
    return net.eval()


class TorchOrientationEstimator(OrientationEstimator):
    def __init__(self, checkpoint: Path) -> None:
        self.net = load_checkpoint(checkpoint)
        super().__init__(heading_meta(self.net.cfg))

    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        import torch

        with torch.no_grad():
            phi, conf = self.net.heading(torch.from_numpy(batch))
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
            return self.net.heading(x)

    size = net.cfg.crop_px
    meta = heading_meta(net.cfg)
    with quiet_torch_export():
        _export(Decoded().eval(), size, meta, out)
    write_metadata(Path(out), meta)
    # The file says all the sidecar .json said, and nothing else read it. An older export's
    # sidecar left beside a new file would contradict it (and be refused): it goes.
    sidecar(Path(out)).unlink(missing_ok=True)
    return Path(out)


def _export(module: object, size: int, meta: HeadingModelMeta, out: Path) -> None:
    import torch

    torch.onnx.export(
        module,
        (torch.zeros(1, 3, size, size),),
        str(out),
        input_names=[meta.input_name],
        output_names=[meta.heading_output, meta.confidence_output],
        dynamic_axes={
            meta.input_name: {0: "n"},
            meta.heading_output: {0: "n"},
            meta.confidence_output: {0: "n"},
        },
        opset_version=17,
        dynamo=False,
    )


def sidecar(path: Path) -> Path:
    """The .json beside an ONNX file that exports before the metadata wrote instead."""
    return Path(path).with_suffix(".json")


def _sidecar_meta(path: Path) -> HeadingModelMeta:
    """An older file's settings, from its sidecar: the network's config, as exported."""
    side = sidecar(path)
    if not side.is_file():
        raise CamservoError(
            f"orientation model {str(path)!r} has no metadata and no {side.name} beside it"
        )
    try:
        saved = json.loads(side.read_text())
        # sidecars predate mirror_average: their graphs read one crop
        return heading_meta(OrientNetConfig.model_validate({"mirror_average": False, **saved}))
    except (ValueError, TypeError) as err:  # pydantic's ValidationError is a ValueError
        raise CamservoError(f"orientation model sidecar {str(side)!r} is malformed") from err


def _check_sidecar(path: Path, meta: HeadingModelMeta) -> None:
    """A sidecar beside a file with metadata must agree with it on what it says."""
    side = sidecar(path)
    if not side.is_file():
        return
    old = _sidecar_meta(path)
    for key in ("input_hw", "crop_margin"):
        inside, beside = getattr(meta, key), getattr(old, key)
        if inside != beside:
            raise CamservoError(
                f"orientation model {str(path)!r}: metadata key {key!r} {inside} disagrees "
                f"with {side.name}'s {beside}; delete the stale {side.name}"
            )


class OnnxOrientationEstimator(OrientationEstimator):
    """The export on ONNX Runtime, using its file's metadata (older files: their sidecar)."""

    def __init__(self, path: Path, threads: int = 0) -> None:
        path = Path(path)
        self.session = cpu_session(path, "orientation model", threads)
        where = f"orientation model {str(path)!r}"
        meta = session_metadata(self.session, HeadingModelMeta, where)
        if meta is None:
            meta = _sidecar_meta(path)
        else:
            _check_sidecar(path, meta)
        check_input(self.session, meta, where)
        super().__init__(meta)

    def _phi_conf(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self.meta
        phi, conf = self.session.run([m.heading_output, m.confidence_output], {m.input_name: batch})
        return phi, conf
