"""The spin step's functions behind the CLI: record, annotate (simulated), label."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from camservo.config import load_json, write_json
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Result, ignore
from camservo.io.devices import Operator
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths as Deployment
from camservo.spin.calibrate import calibrate_rotation
from camservo.spin.interpolate import SpinLabelCounts, interpolate_spins
from camservo.spin.schema import (
    SPINS_FILE,
    LabelledFrame,
    RotationCalibration,
    SpinAnnotations,
    SpinLabels,
    SpinSession,
    WantedBox,
)

# A spin whose robot was found in fewer of its frames than this asks for one more box.
RELIABLE_SHARE = 0.9


def load_session(deploy: Deployment) -> SpinSession:
    path = deploy.require(deploy.spin_recording / SPINS_FILE, "camservo spin")
    return load_json(path, SpinSession, "spin session")


def load_annotations(deploy: Deployment) -> SpinAnnotations:
    return load_json(deploy.spin_annotations, SpinAnnotations, "annotations")


@dataclass(frozen=True)
class LabelSummary:
    labels: SpinLabels
    rotation: RotationCalibration
    spins: list[SpinLabelCounts]

    @property
    def fallbacks(self) -> int:
        """Frames without a refined box of their own."""
        return sum(c.fallbacks for c in self.spins)


def label_spins(
    deploy: Deployment, method: str, events: EventSink = ignore, operator: Operator | None = None
) -> LabelSummary:
    """Interpolate a box for every spin frame and calibrate the rotation model.

    A spin where the robot was found in fewer than RELIABLE_SHARE of its frames asks the
    operator for one more box, in the middle of its longest stretch without one; with
    boxes drawn, the spins are labelled again through them."""
    summary, result = _label_spins(deploy, method, events)
    requests = [(w.spin, w.frame) for w in summary.labels.wanted_boxes]
    drawn = operator.draw_more_spin_boxes(deploy, requests, events) if requests and operator else 0
    if drawn:
        summary, result = _label_spins(deploy, method, events)
    else:
        for spin, frame in requests:
            c = summary.spins[spin]
            events(
                Message(
                    "label_spins",
                    f"spin {spin + 1}: the robot was found in {c.refined} of its {c.frames} "
                    f"frames; draw one more box on frame {frame} (camservo gui's Spins panel "
                    "opens there, or the spin's more_boxes in annotations.json) and label "
                    "the spins again",
                    "warn",
                )
            )
    events(result)  # last: the step's closing line
    return summary


def more_box_requests(
    counts: list[SpinLabelCounts], annotations: SpinAnnotations
) -> list[tuple[int, int]]:
    """(spin, frame) for each spin whose labels look unreliable, and that has no box
    drawn on that frame yet."""
    requests = []
    for k, (c, spin) in enumerate(zip(counts, annotations.spins, strict=True)):
        drawn = {f for f, _ in spin.drawn()}
        frame = c.widest_gap_frame
        if c.refined < RELIABLE_SHARE * c.frames and frame is not None and frame not in drawn:
            requests.append((k, frame))
    return requests


def _label_spins(deploy: Deployment, method: str, events: EventSink) -> tuple[LabelSummary, Result]:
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
        boxes, counts = interpolate_spins(rec, annotations, method, session.turns)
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
        wanted_boxes=[
            WantedBox(spin=k, frame=f) for k, f in more_box_requests(counts, annotations)
        ],
    )
    write_json(labels, deploy.spin_labels)
    write_json(rotation, deploy.rotation_calibration)
    summary = LabelSummary(labels, rotation, counts)
    own = ", ".join(f"{c.refined}/{c.frames}" for c in counts)
    message = (
        f"labelled {len(labels.frames)} frames ({labels.method}; boxes of their own per spin "
        f"{own}); turn model {rotation.s_per_rad:.3f} s/rad +- {rotation.s_per_rad_std:.3f} at "
        f"{rotation.commanded_omega_radps:g} rad/s commanded"
    )
    figures = {
        "frames": len(labels.frames),
        "fallbacks": summary.fallbacks,
        "spins": [asdict(c) for c in counts],
        "unreadable_frames": len(rec.unreadable),
        **rotation.model_dump(mode="json", by_alias=True),
    }
    return summary, Result("label_spins", figures, message)
