"""What the operator draws or uploads, checked before it reaches a file.

Geometry posted by the page (or an uploaded file) goes through the same schemas the
steps load (Geofence, ImagePath, SpinAnnotations), on the camera's picture size; any
problem is one line naming the thing and the problem.
"""

from __future__ import annotations

import threading
from pathlib import Path

from pydantic import BaseModel, ValidationError

from camservo.config import describe_validation_error, load_json, write_json
from camservo.control.path import ImagePath
from camservo.errors import CamservoError
from camservo.geometry import check_drawing
from camservo.io.recording import Recording
from camservo.io.recording_format import encode_jpeg
from camservo.paths import DeploymentPaths as Deployment
from camservo.spin.interpolate import linear_boxes
from camservo.spin.schema import (
    SPINS_FILE,
    SpinAnnotation,
    SpinAnnotations,
    SpinLabels,
    SpinSession,
)
from camservo.wander.geofence import Geofence


class DrawnError(CamservoError):
    """Posted geometry that cannot be used: HTTP 422 with this one line."""


def _validated(
    model: type[BaseModel],
    what: str,
    key: str,
    body: object,
    image_wh: tuple[int, int],
    max_points: int,
) -> BaseModel:
    if not isinstance(body, dict):
        raise DrawnError(f"{what}: the body must be a JSON object with {key!r}")
    points = body.get(key)
    if not isinstance(points, list):
        raise DrawnError(f"{what}: {key} must be a list of [u, v] points in pixels")
    if len(points) > max_points:
        raise DrawnError(f"{what}: {key} has {len(points)} points, at most {max_points}")
    # An uploaded file says which picture it was drawn on; a drawing is on this camera's.
    data = {**body, "image_wh": body.get("image_wh", list(image_wh))}
    try:
        parsed = model.model_validate(data)
    except ValidationError as err:
        raise DrawnError(f"{what}: {describe_validation_error(err)}") from err
    try:
        drawn_wh = parsed.image_wh  # type: ignore[attr-defined]
        check_drawing(what, "from the page", drawn_wh, getattr(parsed, key), image_wh)
    except CamservoError as err:
        raise DrawnError(str(err)) from err
    return parsed


def save_geofence(
    deploy: Deployment, body: object, image_wh: tuple[int, int], max_points: int
) -> Geofence:
    fence = _validated(Geofence, "geofence", "polygon_px", body, image_wh, max_points)
    write_json(fence, deploy.geofence)
    return fence  # type: ignore[return-value]


def save_path(
    deploy: Deployment,
    body: object,
    image_wh: tuple[int, int],
    max_points: int,
    robot: str | None = None,
) -> ImagePath:
    """The path (robot: that robot's, of several), checked, then written."""
    what = "path" if robot is None else f"path of {robot}"
    path = _validated(ImagePath, what, "corners_px", body, image_wh, max_points)
    write_json(path, deploy.path_file if robot is None else deploy.robot_path_file(robot))
    return path  # type: ignore[return-value]


def load_drawn(deploy: Deployment, what: str, robot: str | None = None) -> dict | None:
    """The saved geofence or path (robot: that robot's path) as JSON, or None when there
    is none yet."""
    if what == "geofence":
        file, model = deploy.geofence, Geofence
    else:
        file, model = (
            (deploy.path_file if robot is None else deploy.robot_path_file(robot)),
            ImagePath,
        )
    if not file.exists():
        return None
    return load_json(file, model, what).model_dump(mode="json", by_alias=True)


class SpinFrames:
    """The spin recording, for the annotation panel: its spins, their frames, the boxes."""

    def __init__(self, deploy: Deployment) -> None:
        self.deploy = deploy
        self._lock = threading.Lock()
        self._rec: tuple[float, Recording] | None = None

    def session(self) -> SpinSession:
        spins = self.deploy.spin_recording / SPINS_FILE
        if not spins.exists():
            raise DrawnError("no spin recording yet: run the spin procedure first")
        return load_json(spins, SpinSession, "spin session")

    def _recording(self) -> Recording:
        marker = self.deploy.spin_recording / SPINS_FILE
        stamp = marker.stat().st_mtime if marker.exists() else -1.0
        if self._rec is None or self._rec[0] != stamp:
            if self._rec is not None:
                self._rec[1].close()
            self._rec = (stamp, Recording(self.deploy.spin_recording))
        return self._rec[1]

    def frame_jpeg(self, index: int, quality: int = 85) -> bytes:
        self.session()
        with self._lock:
            rec = self._recording()
            if not 0 <= index < len(rec):
                raise DrawnError(f"frame {index} is not in the spin recording ({len(rec)} frames)")
            return encode_jpeg(rec.frame(index).image_bgr, quality).tobytes()

    def _saved(self) -> dict[tuple[int, int], SpinAnnotation]:
        """The saved annotations by (first, last) frame; {} where there are none yet."""
        if not self.deploy.spin_annotations.exists():
            return {}
        saved = load_json(self.deploy.spin_annotations, SpinAnnotations, "annotations")
        return {(a.first_frame, a.last_frame): a for a in saved.spins}

    def listing(self) -> dict:
        session = self.session()
        drawn: dict[tuple[int, int], SpinAnnotation] = {}
        note = None
        try:
            drawn = self._saved()
        except CamservoError as err:
            note = str(err)
        wanted, labels_note = self._wanted_frames()
        note = note or labels_note
        spins = []
        for k, s in enumerate(session.spins):
            a = drawn.get((s.first_frame, s.last_frame))
            have = {b.frame for b in a.more_boxes} if a else set()
            asked = [f for f in wanted if s.first_frame < f < s.last_frame and f not in have]
            spins.append(
                {
                    "index": k,
                    "first_frame": s.first_frame,
                    "last_frame": s.last_frame,
                    "first_box_xyxy_px": list(a.first_box_xyxy_px) if a else None,
                    "last_box_xyxy_px": list(a.last_box_xyxy_px) if a else None,
                    "more_boxes": [
                        {"frame": b.frame, "box_xyxy_px": list(b.box_xyxy_px)}
                        for b in (a.more_boxes if a else [])
                    ],
                    # The label step's ask: one more box on this frame (None: no ask).
                    "wanted_frame": asked[0] if asked else None,
                }
            )
        return {
            "image_wh": list(session.image_wh),
            "spins": spins,
            "annotations_file": str(Path(self.deploy.spin_annotations)),
            "note": note,
        }

    def _wanted_frames(self) -> tuple[list[int], str | None]:
        """The frames the last label step asked one more box for, and a note when its
        labels file cannot be read (the panel works without it)."""
        if not self.deploy.spin_labels.exists():
            return [], None
        try:
            labels = load_json(self.deploy.spin_labels, SpinLabels, "labels")
        except CamservoError as err:
            return [], str(err)
        return [w.frame for w in labels.wanted_boxes], None

    def save(self, body: object) -> tuple[SpinAnnotations, list[int]]:
        """Write the spins that have both boxes; (what was written, the spins left out)."""
        session = self.session()
        if not isinstance(body, dict) or not isinstance(body.get("spins"), list):
            raise DrawnError("annotations: the body must be a JSON object with a 'spins' list")
        if len(body["spins"]) > len(session.spins):
            raise DrawnError(
                f"annotations: {len(body['spins'])} spins given, the recording has "
                f"{len(session.spins)}"
            )
        recorded = {(s.first_frame, s.last_frame) for s in session.spins}
        # Boxes drawn inside a spin (asked for by the label step) are kept across a save
        # of the panel's first and last boxes.
        try:
            more = {k: a.more_boxes for k, a in self._saved().items()}
        except CamservoError:
            more = {}  # a damaged file is what this save replaces
        spins, left_out = [], []
        for k, spin in enumerate(body["spins"]):
            if not isinstance(spin, dict):
                raise DrawnError(f"annotations: spin {k} must be a JSON object")
            if spin.get("first_box_xyxy_px") is None or spin.get("last_box_xyxy_px") is None:
                left_out.append(k)
                continue
            frames = (spin.get("first_frame"), spin.get("last_frame"))
            whole = all(isinstance(f, int) and not isinstance(f, bool) for f in frames)
            if not whole or frames not in recorded:
                raise DrawnError(f"annotations: spin {k}'s frames are not a recorded spin")
            if "more_boxes" not in spin and frames in more:
                spin = {**spin, "more_boxes": [b.model_dump() for b in more[frames]]}
            spins.append(spin)
        if not spins:
            raise DrawnError("annotations: no spin has both boxes drawn yet")
        try:
            annotations = SpinAnnotations.model_validate(
                {"image_wh": list(session.image_wh), "spins": spins}
            )
        except ValidationError as err:
            raise DrawnError(f"annotations: {describe_validation_error(err)}") from err
        write_json(annotations, self.deploy.spin_annotations)
        return annotations, left_out

    def boxes(self, body: object) -> dict:
        """Boxes through one spin: linear between the two drawn, and the labelled ones
        (`label spins`, motion-refined) when there are labels for its frames."""
        session = self.session()
        try:
            spin = SpinAnnotation.model_validate(body)
            SpinAnnotations(image_wh=session.image_wh, spins=[spin])
        except ValidationError as err:
            raise DrawnError(f"spin boxes: {describe_validation_error(err)}") from err
        with self._lock:
            n_frames = len(self._recording())
        # The answer has one box per frame: only the recording's frames, however many asked.
        if spin.last_frame >= n_frames:
            raise DrawnError(
                f"spin boxes: last_frame {spin.last_frame} is not in the spin recording "
                f"({n_frames} frames)"
            )
        linear = {i: list(b.xyxy_px) for i, b in linear_boxes(spin).items()}
        labelled: dict[int, list[float]] = {}
        if self.deploy.spin_labels.exists():
            labels = load_json(self.deploy.spin_labels, SpinLabels, "labels")
            labelled = {
                f.frame: list(f.box_xyxy_px)
                for f in labels.frames
                if spin.first_frame <= f.frame <= spin.last_frame
            }
        return {"linear": linear, "labelled": labelled}

    def close(self) -> None:
        with self._lock:
            if self._rec is not None:
                self._rec[1].close()
                self._rec = None
