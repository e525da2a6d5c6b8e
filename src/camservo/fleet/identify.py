"""Active identification: which track is which robot, found by asking each robot to move.

Identical robots look the same, and marker-free trackers swap them when they cross.
camservo commands every robot it sees, so it can ask: each robot in turn is given a small,
safe motion (a short turn on the spot; a second probe turns it back) while every
other robot is held still, and the track that answers is that robot. A track answers with its
box (a long robot's outline swings about its axle, any robot's box shifts a little) and,
where a heading network serves the robots, with its heading, which turns with the robot.

A track that changed less than the settings call an answer, or not clearly more than
another track, answers nothing: that robot stays unidentified and gets only STOP. Every
robot is stopped when the identification ends, however it ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from camservo.angles import wrap_pi
from camservo.events import EventSink, Message, Result, ignore
from camservo.fleet.config import IdentifyConfig
from camservo.interrupt import StopRequest
from camservo.io.base import FrameSource, RobotLink
from camservo.types import STOP, Box, Frame, Twist

STEP = "identify"
# The share of the motion's frames a track must have changed in, at least, for the
# change to count: a heading network's odd flip on a robot standing still is not one.
ANSWER_QUANTILE = 0.75


@dataclass(frozen=True)
class Seen:
    """One track in one frame: its box, its detection score, where a heading network
    serves, its heading and the network's confidence in it, and, where the detector
    tells several robot models apart, the model it saw."""

    box: Box
    phi_rad: float | None = None
    score: float = 1.0
    confidence: float = 1.0
    model: str | None = None


Look = Callable[[Frame], dict[int, Seen]]
"""A frame -> what each track (by its tracker id) shows in it; called on every frame."""


@dataclass
class Identification:
    tracks: dict[str, int] = field(default_factory=dict)  # robot name -> its track id
    unidentified: list[str] = field(default_factory=list)  # no track answered (or stopped)
    responses: dict[str, dict[int, float]] = field(default_factory=dict)  # the last probe's


def _box_change(reference: Box, box: Box) -> float:
    """How far a box moved or changed shape from the reference, in robot sizes."""
    (ru, rv), (u, v) = reference.centre_px, box.centre_px
    change = abs(u - ru) + abs(v - rv)
    change += abs(box.width_px - reference.width_px) + abs(box.height_px - reference.height_px)
    return change / max(1.0, math.hypot(reference.width_px, reference.height_px))


def response(reference: list[Seen], moving: list[Seen | None], cfg: IdentifyConfig) -> float:
    """How clearly one track answered a probe, in units of an answer (1: just one): its
    change from its still reference, reached in a quarter of the motion's frames at least.
    A track not seen still, or never seen moving, answers nothing."""
    seen = [s for s in moving if s is not None]
    if not reference or not seen:
        return 0.0
    ref_box = Box.from_xyxy(np.median([s.box.xyxy_px for s in reference], axis=0))
    box = [_box_change(ref_box, s.box) for s in seen]
    box += [0.0] * (len(moving) - len(seen))  # a frame without the track shows no change
    out = float(np.quantile(box, ANSWER_QUANTILE)) / cfg.box_change
    ref_phis = [phi for s in reference if (phi := _heading(s, cfg)) is not None]
    if ref_phis:
        ref_phi = math.atan2(np.mean(np.sin(ref_phis)), np.mean(np.cos(ref_phis)))
        phis = [phi for s in seen if (phi := _heading(s, cfg)) is not None]
        turned = [abs(float(wrap_pi(phi - ref_phi))) for phi in phis]
        turned += [0.0] * (len(moving) - len(turned))
        out = max(out, float(np.quantile(turned, ANSWER_QUANTILE)) / cfg.heading_change_rad)
    return out


def _heading(seen: Seen, cfg: IdentifyConfig) -> float | None:
    """The heading, where the network is sure enough of it to watch it turn."""
    ok = seen.phi_rad is not None and seen.confidence >= cfg.min_heading_confidence
    return seen.phi_rad if ok else None


def answer(responses: dict[int, float], cfg: IdentifyConfig) -> int | None:
    """The track that answered: the strongest, if it is an answer and clearly the
    strongest (margin times the runner-up); None otherwise."""
    ranked = sorted(responses.items(), key=lambda kv: -kv[1])
    if not ranked or ranked[0][1] < 1.0:
        return None
    runner_up = ranked[1][1] if len(ranked) > 1 else 0.0
    return ranked[0][0] if ranked[0][1] >= cfg.margin * runner_up else None


def probe_s(cfg: IdentifyConfig) -> float:
    """How long one probe lasts."""
    return cfg.settle_s + cfg.turn_rad / cfg.omega_radps + cfg.watch_s


def _probe_twist(t_s: float, cfg: IdentifyConfig, direction: float = 1.0) -> Twist:
    """The probe's command t_s into it: still, turn (direction: +1 left, -1 right), still."""
    if cfg.settle_s <= t_s < cfg.settle_s + cfg.turn_rad / cfg.omega_radps:
        return Twist(0.0, math.copysign(cfg.omega_radps, direction))
    return STOP


def probe(
    camera: FrameSource,
    look: Look,
    links: dict[str, RobotLink],
    name: str,
    cfg: IdentifyConfig,
    stop: StopRequest | None = None,
    direction: float = 1.0,
    model: str | None = None,
) -> dict[int, float] | None:
    """Probe one robot, every other held still: the response of each track of its model
    (any track where it is None); None when a stop was requested before the probe ended
    (half a probe decides nothing)."""
    end_s = probe_s(cfg)
    reference: dict[int, list[Seen]] = {}
    moving: list[dict[int, Seen]] = []
    t0_s: float | None = None
    twist = STOP
    while True:
        if stop is not None and stop.requested:
            return None
        for other, link in links.items():
            link.send(twist if other == name else STOP)
        frame = camera.read()
        t0_s = frame.t_s if t0_s is None else t0_s
        t_s = frame.t_s - t0_s
        seen = look(frame)
        if t_s < cfg.settle_s:
            for track_id, s in seen.items():
                reference.setdefault(track_id, []).append(s)
        else:
            moving.append(seen)
        if t_s >= end_s:
            break
        twist = _probe_twist(t_s, cfg, direction)
    return {
        track_id: response(ref, [m.get(track_id) for m in moving], cfg)
        for track_id, ref in reference.items()
        if is_model(ref, model)
    }


def is_model(seen: list[Seen], model: str | None) -> bool:
    """Whether a track shows the model (the one it was seen as most): only a track of
    the probed robot's model can be that robot. Either unknown: any track can."""
    models = [s.model for s in seen if s.model is not None]
    if not model or not models:
        return True
    return max(sorted(set(models)), key=models.count) == model


def identify(
    camera: FrameSource,
    look: Look,
    links: dict[str, RobotLink],
    cfg: IdentifyConfig,
    names: list[str] | None = None,
    events: EventSink = ignore,
    stop: StopRequest | None = None,
    taken: frozenset[int] = frozenset(),
    models: Mapping[str, str] | None = None,
) -> Identification:
    """Probe each named robot (all by default) in turn until a track answers it, at most
    cfg.attempts times; a track answers one robot at most, and none of taken (the tracks
    of robots known already). models: each robot's model, where the look tells models
    apart (only a track of its model answers a robot). Every robot stops at the end."""
    result = Identification()
    todo = list(names if names is not None else links)
    models = models or {}
    try:
        for name in todo:
            track_id = _identify_one(
                camera, look, links, name, cfg, result, events, stop, taken, models.get(name)
            )
            if track_id is None:
                result.unidentified.append(name)
            else:
                result.tracks[name] = track_id
            if stop is not None and stop.requested:
                result.unidentified += todo[todo.index(name) + 1 :]
                break
    finally:
        for link in links.values():
            link.stop()
    events(Result(STEP, {"tracks": result.tracks, "unidentified": result.unidentified}))
    return result


def _identify_one(
    camera: FrameSource,
    look: Look,
    links: dict[str, RobotLink],
    name: str,
    cfg: IdentifyConfig,
    result: Identification,
    events: EventSink,
    stop: StopRequest | None,
    taken: frozenset[int],
    model: str | None,
) -> int | None:
    """Probe one robot until a track not yet taken answers, at most cfg.attempts times."""
    for attempt in range(cfg.attempts):
        direction = 1.0 if attempt % 2 == 0 else -1.0  # the second turns it back
        responses = probe(camera, look, links, name, cfg, stop, direction, model)
        if responses is None:
            return None
        for track_id in {*taken, *result.tracks.values()}:
            responses.pop(track_id, None)
        result.responses[name] = responses
        track_id = answer(responses, cfg)
        if track_id is not None:
            events(Message(STEP, f"{name} is track {track_id}"))
            return track_id
        events(Message(STEP, f"{name}: no track answered probe {attempt + 1}", "warn"))
    return None
