"""The spin step's functions behind the CLI: record, annotate (simulated), label."""

from __future__ import annotations

from dataclasses import dataclass

from camservo.config import load_json, write_json
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Result, ignore
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths as Deployment
from camservo.spin.calibrate import calibrate_rotation
from camservo.spin.interpolate import interpolate_spins
from camservo.spin.schema import (
    SPINS_FILE,
    LabelledFrame,
    RotationCalibration,
    SpinAnnotations,
    SpinLabels,
    SpinSession,
)


def load_session(deploy: Deployment) -> SpinSession:
    path = deploy.require(deploy.spin_recording / SPINS_FILE, "camservo spin")
    return load_json(path, SpinSession, "spin session")


def load_annotations(deploy: Deployment) -> SpinAnnotations:
    return load_json(deploy.spin_annotations, SpinAnnotations, "annotations")


@dataclass(frozen=True)
class LabelSummary:
    labels: SpinLabels
    rotation: RotationCalibration
    fallbacks: int


def label_spins(deploy: Deployment, method: str, events: EventSink = ignore) -> LabelSummary:
    """Interpolate a box for every spin frame and calibrate the rotation model."""
    deploy.require(deploy.spin_recording, "camservo spin")
    session = load_session(deploy)
    annotations = load_annotations(deploy)
    if tuple(annotations.image_wh) != tuple(session.image_wh):
        raise CamservoError(
            f"annotations {str(deploy.spin_annotations)!r} are for a {annotations.image_wh} "
            f"image, the recording's is {session.image_wh}"
        )
    with Recording(deploy.spin_recording) as rec:
        last = annotations.spins[-1].last_frame
        if last >= len(rec):
            raise CamservoError(
                f"annotations {str(deploy.spin_annotations)!r}: frame {last} is past the "
                f"recording's {len(rec)} frames"
            )
        rotation = calibrate_rotation(
            annotations, rec.times_s, session.commanded_omega_radps, session.turns
        )
        boxes, fallbacks = interpolate_spins(rec, annotations, method)
        unreadable = rec.unreadable_note()
    if unreadable is not None:
        events(Message("label_spins", unreadable, "warn"))
    labels = SpinLabels(
        method=method,
        image_wh=annotations.image_wh,
        frames=[
            LabelledFrame(frame=i, spin=k, box_xyxy_px=b.xyxy_px)
            for i, (k, b) in sorted(boxes.items())
        ],
    )
    write_json(labels, deploy.spin_labels)
    write_json(rotation, deploy.rotation_calibration)
    message = (
        f"labelled {len(labels.frames)} frames ({labels.method}, {fallbacks} kept the linear "
        f"box); turn model {rotation.s_per_rad:.3f} s/rad +- {rotation.s_per_rad_std:.3f} at "
        f"{rotation.commanded_omega_radps:g} rad/s commanded"
    )
    figures = {
        "frames": len(labels.frames),
        "fallbacks": fallbacks,
        "unreadable_frames": len(rec.unreadable),
        **rotation.model_dump(mode="json", by_alias=True),
    }
    events(Result("label_spins", figures, message))
    return LabelSummary(labels, rotation, fallbacks)
