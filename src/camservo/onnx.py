"""One way to open an ONNX Runtime session on the CPU, for the detector and the heading net.

ONNX Runtime's intra-op threads spin-wait between runs by default. In the control loop
that busy-waiting takes the cores from everything else that shares them (the camera's
decoder, the GUI's live view, a browser on the same machine), so spinning is off. On the
2-core machine it made the loop slower, not faster: benchmarks/latency.py's p99 went from
37.7 to 24.2 ms and benchmarks/gui_viewer.py's loop with a viewer from 21-25 to 30 /s.
A model run alone, back to back, is 10-25 % slower without spinning (a whole 640x480
frame 43 ms instead of 39), which only offline whole-frame work notices.

The files also say how to use them: input size, crop, colour order, normalisation, the
heading convention and class names live in each model's metadata (docs/models.md), one
pydantic model per kind here, so that the exporters and the loaders share one definition.
"""

from __future__ import annotations

import contextlib
import json
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Literal, TypeVar, get_args, get_origin

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveFloat,
    PositiveInt,
    ValidationError,
)
from pydantic.fields import FieldInfo

from camservo import __version__
from camservo.errors import CamservoError


@contextlib.contextmanager
def quiet_torch_export() -> Iterator[None]:
    """PyTorch's ONNX export warns for every Slice of step -1 (Lite0's blocks, the heading
    network's mirror flip) that constant folding skips; the graph is right all the same."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Constant folding - Only steps=1")
        yield


def cpu_session(path: Path, what: str, threads: int = 0):
    """An InferenceSession on path; a one-line CamservoError naming `what` if it is unusable.

    threads 0 lets ONNX Runtime pick (one per physical core).
    """
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"{what} {str(path)!r} does not exist")
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:
        raise CamservoError(f"{what} {str(path)!r} is not a usable ONNX model") from err


# --- Metadata inside the files (docs/models.md): what a model needs to be used right ---
#
# Each field is one key of the model's metadata_props, so that Netron and ONNX Runtime's
# custom_metadata_map show it as it is. Text stays plain text; numbers and lists are JSON,
# so `float(meta["crop_margin"])` and `json.loads(meta["mean"])` read them back.

SCHEMA_VERSION = 1
HEADING_SCHEMA = "camservo.heading"
DETECTOR_SCHEMA = "camservo.detector"
# DESIGN.md section 2, said in the file so that no reader has to guess it.
HEADING_CONVENTION = (
    "image heading: radians in [0, 2pi), 0 along +u (right), counter-clockwise on screen "
    "with v down: phi = atan2(-(v2 - v1), u2 - u1); pi/2 is up the screen"
)
DETECTOR_OUTPUT_LAYOUT = (
    "(1, 4 + classes, anchors): cx, cy, w, h in input pixels, then one score per class; "
    "before non-maximum suppression"
)
Triple = tuple[float, float, float]


class _ModelMeta(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    camservo_schema_version: Literal[1] = Field(SCHEMA_VERSION, description="of these keys")
    camservo_version: str = Field(__version__, description="the camservo that exported it")
    input_name: str
    input_hw: tuple[PositiveInt, PositiveInt] = Field(description="the input's (height, width)")
    layout: Literal["NCHW"] = "NCHW"
    colour_order: Literal["RGB", "BGR"] = "RGB"
    pixel_scale: PositiveFloat = Field(1 / 255, description="x = (pixel * scale - mean) / std")
    mean: Triple = Field((0.0, 0.0, 0.0), description="per channel, in colour_order")
    std: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (1.0, 1.0, 1.0)


class HeadingModelMeta(_ModelMeta):
    """orientation.onnx: a crop around the detector's box in, the heading out."""

    camservo_schema: Literal["camservo.heading"] = HEADING_SCHEMA
    input_name: str = "crops"
    mean: Triple = Field(description="per channel, in colour_order (the network's training)")
    std: tuple[PositiveFloat, PositiveFloat, PositiveFloat]
    crop: Literal["square"] = Field(
        "square", description="side max(w, h) * (1 + 2 * margin), centred on the box's centre"
    )
    crop_margin: float = Field(ge=0, le=1, description="the box enlarged by this share a side")
    crop_border: Literal["replicate"] = "replicate"
    crop_resize: Literal["linear"] = Field("linear", description="one affine warp, bilinear")
    heading_output: str = Field("phi", description="(N,) heading in radians, decoded")
    confidence_output: str = Field("confidence", description="(N,) in [0, 1]")
    heading_convention: Literal[HEADING_CONVENTION] = HEADING_CONVENTION
    network_head: Literal["bins", "regression", "sincos"] = Field(
        "bins", description="what the graph decodes inside it; the outputs are the same"
    )
    n_bins: PositiveInt | None = Field(None, description="the bins head's bins")
    mirror_average: bool = Field(
        False,
        description="the graph also reads each crop's mirror image and averages the two "
        "headings inside it; the outputs are the same",
    )
    # A network trained on recorded (JPEG) crops is unsure on a raw render's pixel noise:
    # the minibot's, upsampled twice, at confidence 0.2 instead of 0.9.
    trained_on_jpeg_quality: int | None = Field(
        None,
        ge=1,
        le=100,
        description="the training frames' JPEG quality: a live crop's pixels go through the "
        "same codec before the network (null: as they come)",
    )


class DetectorModelMeta(_ModelMeta):
    """detector.onnx, detector_window.onnx: a whole frame (or a window) in, boxes out."""

    camservo_schema: Literal["camservo.detector"] = DETECTOR_SCHEMA
    input_name: str = "images"
    resize: Literal["letterbox"] = Field(
        "letterbox", description="keep the aspect ratio, pad centred to input_hw"
    )
    letterbox_fill: int = Field(114, ge=0, le=255, description="the padding's grey")
    output_layout: Literal[DETECTOR_OUTPUT_LAYOUT] = DETECTOR_OUTPUT_LAYOUT
    class_names: tuple[str, ...] = Field(min_length=1)
    score_threshold: float = Field(0.25, gt=0, lt=1, description="the exporter's default")
    iou_threshold: float = Field(0.5, gt=0, lt=1, description="of the non-maximum suppression")


M = TypeVar("M", bound=_ModelMeta)


def _is_text(field: FieldInfo) -> bool:
    """Whether a field's value is stored as plain text (not JSON)."""
    annotation = field.annotation
    if annotation is str:
        return True
    return get_origin(annotation) is Literal and all(
        isinstance(a, str) for a in get_args(annotation)
    )


def metadata_props(meta: _ModelMeta) -> dict[str, str]:
    """The key/value strings that go into a model's metadata_props."""
    fields = type(meta).model_fields
    return {
        key: value if _is_text(fields[key]) else json.dumps(value)
        for key, value in meta.model_dump(mode="json").items()
    }


def write_metadata(path: Path, meta: _ModelMeta) -> None:
    """Put meta into the ONNX file at path, replacing its keys and keeping everyone else's."""
    import onnx

    model = onnx.load(str(path))
    props = metadata_props(meta)
    kept = [(p.key, p.value) for p in model.metadata_props if p.key not in props]
    del model.metadata_props[:]
    for key, value in [*kept, *props.items()]:
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, str(path))


def parse_metadata(props: dict[str, str], kind: type[M], where: str) -> M | None:
    """kind's metadata from a model's key/value strings; None when it has none of its keys.

    where names the file in the one-line CamservoError that a malformed key gives.
    """
    fields = kind.model_fields
    ours = {k: v for k, v in props.items() if k in fields}
    if not ours:
        return None
    values: dict[str, object] = {}
    for key, text in ours.items():
        if _is_text(fields[key]):
            values[key] = text
            continue
        try:
            values[key] = json.loads(text)
        except ValueError:
            raise CamservoError(f"{where}: metadata key {key!r} is not JSON: {text!r}") from None
    try:
        return kind.model_validate(values)
    except ValidationError as err:
        first = err.errors()[0]
        key = str(first["loc"][0]) if first["loc"] else "?"
        shown = f" = {ours[key]!r}" if key in ours else ""
        raise CamservoError(f"{where}: metadata key {key!r}{shown}: {first['msg']}") from None


def session_metadata(session, kind: type[M], where: str) -> M | None:
    """kind's metadata from an open InferenceSession (parse_metadata)."""
    return parse_metadata(dict(session.get_modelmeta().custom_metadata_map), kind, where)


def check_input(session, meta: _ModelMeta, where: str) -> None:
    """The graph's input must be the one the metadata names, of its size."""
    inputs = {i.name: i.shape for i in session.get_inputs()}
    if meta.input_name not in inputs:
        raise CamservoError(
            f"{where}: metadata key 'input_name' {meta.input_name!r} is not an input of the "
            f"graph ({', '.join(inputs)})"
        )
    hw = tuple(inputs[meta.input_name][2:4])
    if all(isinstance(x, int) for x in hw) and hw != meta.input_hw:
        raise CamservoError(
            f"{where}: metadata key 'input_hw' {list(meta.input_hw)} is not the graph's "
            f"input size {list(hw)}"
        )
