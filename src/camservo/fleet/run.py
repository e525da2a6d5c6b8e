"""Several robots at once from one camera, each on its own task: a path or a geofence.

One loop reads the camera and tracks every robot box (a `Look`). A robot gets commands
only while its track is known: at the start each robot is identified by asking it to
turn (`camservo.fleet.identify`), and a robot whose track is lost for `lost_s`, or
whose box comes to touch another's, is identified again once a track no robot owns is
seen; until then it gets only STOP. Every other robot is held still while
one is probed. The known robots do their tasks (camservo.fleet.tasks), each with its
own safety checks and limits, and keep apart by the priority rule of
`camservo.fleet.separation`, from each other and from every box no robot owns.

A safety fault of any robot (one that latches, or a stop that lasts beyond give_up_s),
a link that fails, a frozen picture, a stop request, Ctrl-C, SIGTERM or an exception
stops every robot.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field

from camservo.control.config import SafetyConfig
from camservo.control.safety import CommandLimiter, standstill
from camservo.errors import CamservoError
from camservo.events import EventSink, ignore
from camservo.fleet.config import FleetConfig
from camservo.fleet.identify import Look, Seen, identify, is_model
from camservo.fleet.separation import Give, backing, give_way
from camservo.fleet.tasks import Task
from camservo.interrupt import StopRequest, stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.stall import FrozenPictureWatch
from camservo.types import STOP, Frame, RobotPose, Twist


@dataclass
class FleetRobot:
    """One robot of the fleet: its name, its link, its task and its model (the
    detector's class; empty: any track can be it)."""

    name: str
    link: RobotLink
    task: Task
    model: str = ""


@dataclass
class _Member:
    robot: FleetRobot
    limiter: CommandLimiter
    track_id: int | None = None
    last_seen_s: float | None = None
    sent: Twist = STOP
    faulted_since_s: float | None = None
    failed_rounds: int = 0  # identification rounds that left it unidentified
    touching: bool = False  # its box overlaps another's
    held: bool = True  # it stood for something other than its task since its last step

    @property
    def task(self) -> Task:
        return self.robot.task

    @property
    def name(self) -> str:
        return self.robot.name


@dataclass(frozen=True)
class FleetStep:
    """One pass of the loop: per robot, its track, pose, command and why it stood, and
    the robots whose task is done."""

    t_s: float
    tracks: dict[str, int | None]
    poses: dict[str, RobotPose | None]
    commands: dict[str, Twist]
    reasons: dict[str, str | None]
    done: frozenset[str] = frozenset()
    frame: Frame | None = None  # the frame it answered; None: none came this pass


@dataclass
class FleetSummary:
    completed: bool = False
    frames: int = 0
    seconds: float = 0.0
    fault: str | None = None
    interrupted: bool = False
    identifications: int = 0  # probes of a robot that found its track
    # Per round of identification: its time over the robots it probed, seconds.
    identify_s_per_robot: list[float] = field(default_factory=list)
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
    """Drive every robot until its task is done; every robot stops on every way out."""
    members = [_member(r, safety_cfg) for r in robots]
    links = {r.name: r.link for r in robots}
    summary = FleetSummary()
    try:
        with stop_on_signals() as signals:
            stop = _AnyStop([r for r in (signals, stop_request) if r is not None])
            t0_s = last_frame_t_s = None
            picture = FrozenPictureWatch(safety_cfg.frame_timeout_s)
            while not stop.requested:
                frame = camera.read_within(safety_cfg.frame_timeout_s)
                if frame is not None and frame.t_s == last_frame_t_s:
                    frame = None  # a live source's newest frame, handed out again
                last_frame_t_s = frame.t_s if frame is not None else last_frame_t_s
                now_s = camera.now_s()
                t0_s = now_s if t0_s is None else t0_s
                if frame is not None and camera.repeats_pictures:
                    moving = any(not m.sent.is_zero for m in members)
                    picture.update(now_s, frame.image_bgr, moving)
                seen = look(frame) if frame is not None else {}
                _lose_identities(members, seen, now_s, cfg)
                t_s = frame.t_s if frame is not None else now_s
                poses, obstacles = _poses(members, seen, t_s), _unowned(members, seen, t_s)
                step = _Step(now_s, last_frame_t_s, picture.frozen, frame)
                fault = _drive(members, poses, obstacles, step, cfg, safety_cfg, on_step)
                summary.frames += frame is not None
                if fault is None and _free_track_to_probe(members, seen):
                    fault = _identify_unknown(
                        camera, look, links, members, cfg, events, stop, summary
                    )
                summary.seconds = now_s - t0_s
                if fault is not None:
                    summary.fault = fault
                    break
                if all(m.task.done for m in members):
                    summary.completed = True
                    break
                if summary.seconds > max_duration_s:
                    summary.fault = f"not every robot finished its task in {max_duration_s:g} s"
                    break
            summary.interrupted = stop.requested
    finally:
        for link in links.values():
            with contextlib.suppress(CamservoError, OSError):
                link.stop()
    summary.completed_robots = [m.name for m in members if m.task.done]
    return summary


@dataclass(frozen=True)
class _Step:
    now_s: float
    frame_t_s: float | None  # the newest frame's time, None before the first
    frozen_picture: bool
    frame: Frame | None = None  # this pass's new frame


def _member(robot: FleetRobot, safety_cfg: SafetyConfig) -> _Member:
    return _Member(robot, CommandLimiter(safety_cfg, *robot.task.limits()))


def _identify_unknown(
    camera: FrameSource,
    look: Look,
    links: dict[str, RobotLink],
    members: list[_Member],
    cfg: FleetConfig,
    events: EventSink,
    stop: StopRequest,
    summary: FleetSummary,
) -> str | None:
    """Probe the robots without a track, every robot held still (counted in summary); the
    fault when a robot has stayed unidentified for cfg.identify_rounds rounds. The time
    spent probing does not count towards a robot's safety.give_up_s."""
    unknown = [m for m in members if m.track_id is None]
    owned = frozenset(m.track_id for m in members if m.track_id is not None)
    start_s = camera.now_s()
    models = {m.name: m.robot.model for m in members}
    found = identify(
        camera, look, links, cfg.identify, [m.name for m in unknown], events, stop, owned, models
    )
    summary.identifications += len(found.tracks)
    summary.identify_s_per_robot.append((camera.now_s() - start_s) / len(unknown))
    fault = None
    for m in members:
        m.sent, m.held = STOP, True  # identify() stopped every robot
        m.limiter.limit(camera.now_s(), STOP)
        if m.name in found.tracks:
            m.track_id, m.last_seen_s = found.tracks[m.name], camera.now_s()
            m.touching = True  # identified as it stands: only a touch after this counts
            m.faulted_since_s, m.failed_rounds = None, 0
        elif m.name in found.unidentified:
            m.failed_rounds += 1
            m.faulted_since_s = camera.now_s()
            if m.failed_rounds >= cfg.identify_rounds and fault is None:
                fault = f"{m.name}: not identified: no track answered {m.failed_rounds} rounds"
    return fault


def _free_track_to_probe(members: list[_Member], seen: dict[int, Seen]) -> bool:
    """Whether a robot has no track and this frame shows a track no robot owns: one that
    can answer a probe (touching another box or not: each track answers for itself)."""
    if all(m.track_id is not None for m in members):
        return False
    owned = {m.track_id for m in members}
    return any(tid not in owned for tid in seen)


def _lose_identities(
    members: list[_Member], seen: dict[int, Seen], now_s: float, cfg: FleetConfig
) -> None:
    """A robot unseen for lost_s (its track gone, or showing another model), or whose box
    comes to touch another track's, is unknown. A robot identified again while its box
    still touches keeps its identity until its box touches anew: the tracker swaps boxes
    as they meet, not while they stand."""
    for m in members:
        if m.track_id is None:
            continue
        if _own(m, seen) is not None:
            m.last_seen_s = now_s
        elif m.last_seen_s is not None and now_s - m.last_seen_s > cfg.lost_s:
            m.track_id = None
    for m in members:
        if m.track_id is None or m.track_id not in seen:
            continue
        box = seen[m.track_id].box
        touching = any(
            box.iou(s.box) > cfg.touch_iou for tid, s in seen.items() if tid != m.track_id
        )
        if touching and not m.touching:
            m.track_id = None
        m.touching = touching


def _poses(members: list[_Member], seen: dict[int, Seen], t_s: float) -> dict[str, RobotPose]:
    """Each known robot's pose this frame; no heading network: a heading of confidence 0."""
    poses = {}
    for m in members:
        s = _own(m, seen)
        if s is None:
            continue
        u, v = s.box.centre_px
        phi, confidence = (s.phi_rad, s.confidence) if s.phi_rad is not None else (0.0, 0.0)
        poses[m.name] = RobotPose(u, v, phi, s.box, t_s, s.score, confidence)
    return poses


def _own(m: _Member, seen: dict[int, Seen]) -> Seen | None:
    """What the robot's track shows this frame; nothing where it shows another model
    (the tracker took a box of another robot's): no pose, and no command, from it."""
    s = seen.get(m.track_id) if m.track_id is not None else None
    return s if s is not None and is_model([s], m.robot.model) else None


def _unowned(members: list[_Member], seen: dict[int, Seen], t_s: float) -> dict[str, RobotPose]:
    """The tracks no robot of the fleet owns, by "track N": a robot that is not driven,
    one whose identity is lost, anyone else's. Every robot keeps clear of them."""
    owned = {m.track_id for m in members if m.track_id is not None}
    return {
        f"track {track}": RobotPose(*s.box.centre_px, 0.0, s.box, t_s, s.score, 0.0)
        for track, s in seen.items()
        if track not in owned
    }


def _ranked(members: list[_Member]) -> list[str]:
    """Highest priority first: the listed order, robots done with their tasks below all."""
    driving = [m.name for m in members if not m.task.done]
    return driving + [m.name for m in members if m.task.done]


def _drive(
    members: list[_Member],
    poses: dict[str, RobotPose],
    obstacles: dict[str, RobotPose],
    step: _Step,
    cfg: FleetConfig,
    safety_cfg: SafetyConfig,
    on_step: Callable[[FleetStep], None] | None,
) -> str | None:
    """One command to every robot; the fault that ends the run, if any. The obstacles
    (tracks no robot owns) rank above every robot: they are not ours to move."""
    wanderers = frozenset(m.name for m in members if m.task.moves_away)
    everyone = {**obstacles, **poses}
    boxes = {n: p.box for n, p in everyone.items()}
    gives = give_way(boxes, [*obstacles, *_ranked(members)], cfg.separation, wanderers)
    reasons: dict[str, str | None] = {}
    fault = None
    for m in members:
        give = gives.get(m.name, Give())
        command, reasons[m.name] = _command(m, poses, everyone, give, step, cfg)
        try:
            m.sent = m.robot.link.send(command)
        except (CamservoError, OSError) as err:
            return f"{m.name}: robot link failed: {err}"
        if m.task.latched is not None:
            fault = fault or f"{m.name}: {m.task.latched}"
        stopped_s = 0.0 if m.faulted_since_s is None else step.now_s - m.faulted_since_s
        if fault is None and stopped_s > safety_cfg.give_up_s:
            fault = f"{m.name}: gave up after {safety_cfg.give_up_s:g} s stopped: {reasons[m.name]}"
    if on_step is not None:
        on_step(
            FleetStep(
                step.now_s,
                {m.name: m.track_id for m in members},
                {m.name: poses.get(m.name) for m in members},
                {m.name: m.sent for m in members},
                reasons,
                frozenset(m.name for m in members if m.task.done),
                step.frame,
            )
        )
    return fault


FROZEN = "frozen picture: the camera's picture stopped changing while robots were told to move"


def _command(
    m: _Member,
    poses: dict[str, RobotPose],
    everyone: dict[str, RobotPose],
    give: Give,
    step: _Step,
    cfg: FleetConfig,
) -> tuple[Twist, str | None]:
    """A robot's command now and why it stands or what it gives way to (None: it drives
    on its task). everyone: the robots' poses and the unowned tracks'."""
    now_s, pose = step.now_s, poses.get(m.name)
    if m.track_id is None:
        m.faulted_since_s = now_s if m.faulted_since_s is None else m.faulted_since_s
        return m.limiter.limit(now_s, STOP), "not identified"
    linked = m.robot.link.reachable
    reason = m.task.check(now_s, step.frame_t_s, pose, m.sent.v_mps, linked)
    reason = FROZEN if step.frozen_picture else reason
    if reason is None and m.task.done:
        m.faulted_since_s = None  # at its end it stands for nobody: no give-up
        return m.limiter.limit(now_s, STOP), None
    if reason is None and give.action is not None:
        m.faulted_since_s = None  # giving way is no fault: the other drives on
        assert pose is not None and give.to is not None  # separation sees only robots seen
        _resume(m, now_s)
        away = m.task.give_way(now_s, pose, everyone[give.to])
        if away is not None:
            return m.limiter.limit(now_s, away), f"moving away from {give.to}"
        backs = give.action == "back"
        reason = f"backing away from {give.to}" if backs else f"giving way to {give.to}"
        m.held = True
        return m.limiter.limit(now_s, backing(cfg.separation) if backs else STOP), reason
    if reason is not None:
        m.faulted_since_s = now_s if m.faulted_since_s is None else m.faulted_since_s
        m.held = True
        still = standstill(reason, now_s - m.faulted_since_s, m.limiter.cfg)
        return m.limiter.limit(now_s, still), reason
    m.faulted_since_s = None
    _resume(m, now_s)
    others = [p for n, p in everyone.items() if n != m.name]
    twist = m.task.step(now_s, pose, others)
    return (m.limiter.last, None) if twist is None else (m.limiter.limit(now_s, twist), None)


def _resume(m: _Member, now_s: float) -> None:
    """Tell the task of a hold, once, before it acts again."""
    if m.held:
        m.task.held(now_s)
        m.held = False
