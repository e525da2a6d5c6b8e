"""Several robots along their own paths at once, from one camera.

One loop reads the camera and tracks every robot box (a `Look`). A robot gets commands
only while its track is known: at the start each robot is identified by asking it to
turn (`camservo.fleet.identify`), and a robot whose track is lost for `lost_s`, or
whose box touches another's, is identified again once a track no robot owns is clear
of the others; until then it gets only STOP. Every other robot is held still while
one is probed. The known robots follow their paths, each with its own follower,
safety monitor and limits, and keep apart by the priority rule of
`camservo.fleet.separation`.

A safety fault of any robot (one that latches, or a stop that lasts beyond give_up_s),
a link that fails, a stop request, Ctrl-C, SIGTERM or an exception stops every robot.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field

from camservo.control.config import SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.safety import CommandLimiter, SafetyMonitor, standstill
from camservo.errors import CamservoError
from camservo.events import EventSink, ignore
from camservo.fleet.config import FleetConfig
from camservo.fleet.identify import Look, Seen, identify
from camservo.fleet.separation import Give, backing, give_way
from camservo.interrupt import StopRequest, stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.types import STOP, RobotPose, Twist


@dataclass
class FleetRobot:
    """One robot of the fleet: its name, its link and the follower of its own path."""

    name: str
    link: RobotLink
    follower: PathFollower


@dataclass
class _Member:
    robot: FleetRobot
    safety: SafetyMonitor
    limiter: CommandLimiter
    track_id: int | None = None
    last_seen_s: float | None = None
    sent: Twist = STOP
    faulted_since_s: float | None = None
    failed_rounds: int = 0  # identification rounds that left it unidentified

    @property
    def name(self) -> str:
        return self.robot.name


@dataclass(frozen=True)
class FleetStep:
    """One pass of the loop: per robot, its track, pose, command and why it stood."""

    t_s: float
    tracks: dict[str, int | None]
    poses: dict[str, RobotPose | None]
    commands: dict[str, Twist]
    reasons: dict[str, str | None]


@dataclass
class FleetSummary:
    completed: bool = False
    frames: int = 0
    seconds: float = 0.0
    fault: str | None = None
    interrupted: bool = False
    identifications: int = 0  # probes of a robot that found its track
    completed_robots: list[str] = field(default_factory=list)


class _AnyStop(StopRequest):
    """Requested when any of the requests is: the signals' and the caller's."""

    def __init__(self, requests: list[StopRequest]) -> None:
        super().__init__()
        self.requests = requests

    @property
    def requested(self) -> bool:
        return any(r.requested for r in self.requests)


def run_fleet(
    camera: FrameSource,
    robots: list[FleetRobot],
    look: Look,
    cfg: FleetConfig,
    safety_cfg: SafetyConfig,
    max_duration_s: float = 600.0,
    on_step: Callable[[FleetStep], None] | None = None,
    stop_request: StopRequest | None = None,
    events: EventSink = ignore,
) -> FleetSummary:
    """Drive every robot to the end of its path; every robot stops on every way out."""
    members = [_member(r, safety_cfg) for r in robots]
    links = {r.name: r.link for r in robots}
    summary = FleetSummary()
    try:
        with stop_on_signals() as signals:
            stop = _AnyStop([r for r in (signals, stop_request) if r is not None])
            t0_s = last_frame_t_s = None
            while not stop.requested:
                frame = camera.read_within(safety_cfg.frame_timeout_s)
                if frame is not None and frame.t_s == last_frame_t_s:
                    frame = None  # a live source's newest frame, handed out again
                last_frame_t_s = frame.t_s if frame is not None else last_frame_t_s
                now_s = camera.now_s()
                t0_s = now_s if t0_s is None else t0_s
                seen = look(frame) if frame is not None else {}
                _lose_identities(members, seen, now_s, cfg)
                poses = _poses(members, seen, frame.t_s if frame is not None else now_s)
                fault = _drive(members, poses, now_s, last_frame_t_s, cfg, safety_cfg, on_step)
                summary.frames += frame is not None
                if fault is None and _free_track_to_probe(members, seen, cfg):
                    found, fault = _identify_unknown(
                        camera, look, links, members, cfg, events, stop
                    )
                    summary.identifications += found
                summary.seconds = now_s - t0_s
                if fault is not None:
                    summary.fault = fault
                    break
                if all(m.robot.follower.done for m in members):
                    summary.completed = True
                    break
                if summary.seconds > max_duration_s:
                    summary.fault = (
                        f"not every robot reached its last corner in {max_duration_s:g} s"
                    )
                    break
            summary.interrupted = stop.requested
    finally:
        for link in links.values():
            with contextlib.suppress(CamservoError, OSError):
                link.stop()
    summary.completed_robots = [m.name for m in members if m.robot.follower.done]
    return summary


def _member(robot: FleetRobot, safety_cfg: SafetyConfig) -> _Member:
    f = robot.follower.cfg
    limiter = CommandLimiter(safety_cfg, f.v_mps, max(f.max_omega_radps, f.turn_omega_radps))
    return _Member(robot, SafetyMonitor(safety_cfg, robot.follower.path), limiter)


def _identify_unknown(
    camera: FrameSource,
    look: Look,
    links: dict[str, RobotLink],
    members: list[_Member],
    cfg: FleetConfig,
    events: EventSink,
    stop: StopRequest,
) -> tuple[int, str | None]:
    """Probe the robots without a track, every robot held still: the number identified,
    and the fault when a robot has stayed unidentified for cfg.identify_rounds rounds.
    The time spent probing does not count towards a robot's safety.give_up_s."""
    unknown = [m for m in members if m.track_id is None]
    owned = frozenset(m.track_id for m in members if m.track_id is not None)
    found = identify(
        camera, look, links, cfg.identify, [m.name for m in unknown], events, stop, owned
    )
    fault = None
    for m in members:
        m.sent = STOP  # identify() stopped every robot
        m.limiter.limit(camera.now_s(), STOP)
        if m.name in found.tracks:
            m.track_id, m.last_seen_s = found.tracks[m.name], camera.now_s()
            m.faulted_since_s, m.failed_rounds = None, 0
        elif m.name in found.unidentified:
            m.failed_rounds += 1
            m.faulted_since_s = camera.now_s()
            if m.failed_rounds >= cfg.identify_rounds and fault is None:
                fault = f"{m.name}: not identified: no track answered {m.failed_rounds} rounds"
    return len(found.tracks), fault


def _free_track_to_probe(members: list[_Member], seen: dict[int, Seen], cfg: FleetConfig) -> bool:
    """Whether a robot has no track and this frame shows a track no robot owns, its box
    touching no other box: one that can answer a probe."""
    if all(m.track_id is not None for m in members):
        return False
    owned = {m.track_id for m in members}
    free = [s for tid, s in seen.items() if tid not in owned]
    return any(
        all(f.box.iou(o.box) <= cfg.touch_iou for o in seen.values() if o is not f) for f in free
    )


def _lose_identities(
    members: list[_Member], seen: dict[int, Seen], now_s: float, cfg: FleetConfig
) -> None:
    """A robot unseen for lost_s, or whose box touches another track's, is unknown."""
    for m in members:
        if m.track_id is None:
            continue
        if m.track_id in seen:
            m.last_seen_s = now_s
        elif m.last_seen_s is not None and now_s - m.last_seen_s > cfg.lost_s:
            m.track_id = None
    for m in members:
        if m.track_id is None or m.track_id not in seen:
            continue
        box = seen[m.track_id].box
        if any(box.iou(s.box) > cfg.touch_iou for tid, s in seen.items() if tid != m.track_id):
            m.track_id = None


def _poses(members: list[_Member], seen: dict[int, Seen], t_s: float) -> dict[str, RobotPose]:
    """Each known robot's pose this frame; no heading network: a heading of confidence 0."""
    poses = {}
    for m in members:
        s = seen.get(m.track_id) if m.track_id is not None else None
        if s is None:
            continue
        u, v = s.box.centre_px
        phi, confidence = (s.phi_rad, s.confidence) if s.phi_rad is not None else (0.0, 0.0)
        poses[m.name] = RobotPose(u, v, phi, s.box, t_s, s.score, confidence)
    return poses


def _ranked(members: list[_Member]) -> list[str]:
    """Highest priority first: the listed order, robots at their last corner below all."""
    driving = [m.name for m in members if not m.robot.follower.done]
    return driving + [m.name for m in members if m.robot.follower.done]


def _drive(
    members: list[_Member],
    poses: dict[str, RobotPose],
    now_s: float,
    frame_t_s: float | None,
    cfg: FleetConfig,
    safety_cfg: SafetyConfig,
    on_step: Callable[[FleetStep], None] | None,
) -> str | None:
    """One command to every robot (frame_t_s: the newest frame's time, None before the
    first); the fault that ends the run, if any."""
    gives = give_way({n: p.box for n, p in poses.items()}, _ranked(members), cfg.separation)
    reasons: dict[str, str | None] = {}
    fault = None
    for m in members:
        pose = poses.get(m.name)
        command, reasons[m.name] = _command(
            m, pose, gives.get(m.name, Give()), now_s, frame_t_s, cfg
        )
        try:
            m.sent = m.robot.link.send(command)
        except (CamservoError, OSError) as err:
            return f"{m.name}: robot link failed: {err}"
        if m.safety.latched is not None:
            fault = fault or f"{m.name}: {m.safety.latched}"
        stopped_s = 0.0 if m.faulted_since_s is None else now_s - m.faulted_since_s
        if fault is None and stopped_s > safety_cfg.give_up_s:
            fault = f"{m.name}: gave up after {safety_cfg.give_up_s:g} s stopped: {reasons[m.name]}"
    if on_step is not None:
        on_step(
            FleetStep(
                now_s,
                {m.name: m.track_id for m in members},
                {m.name: poses.get(m.name) for m in members},
                {m.name: m.sent for m in members},
                reasons,
            )
        )
    return fault


def _command(
    m: _Member,
    pose: RobotPose | None,
    give: Give,
    now_s: float,
    frame_t_s: float | None,
    cfg: FleetConfig,
) -> tuple[Twist, str | None]:
    """A robot's command now and why it stands (None: it drives)."""
    if m.track_id is None:
        m.faulted_since_s = now_s if m.faulted_since_s is None else m.faulted_since_s
        return m.limiter.limit(now_s, STOP), "not identified"
    reason = m.safety.check(now_s, frame_t_s, pose, m.sent.v_mps, False, m.robot.link.reachable)
    if reason is None and give.action is not None:
        backs = give.action == "back"
        reason = f"backing away from {give.to}" if backs else f"giving way to {give.to}"
        twist = backing(cfg.separation) if backs else STOP
        m.faulted_since_s = None  # giving way is no fault: the one it yields to drives on
        return m.limiter.limit(now_s, twist), reason
    if reason is not None:
        m.faulted_since_s = now_s if m.faulted_since_s is None else m.faulted_since_s
        still = standstill(reason, now_s - m.faulted_since_s, m.safety.cfg)
        return m.limiter.limit(now_s, still), reason
    m.faulted_since_s = None
    if m.safety.usable(pose):
        return m.limiter.limit(now_s, m.robot.follower.step(pose)), None
    return m.limiter.last, None  # a short miss or doubt: the last command stands
