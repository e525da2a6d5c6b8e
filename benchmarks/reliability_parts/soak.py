"""The soak: the page follows paths on the simulator in real time while faults are injected.

`Rig` is everything that runs (the simulator, the router, the camera relay, the page, the
monitor); `Soak` drives the page, injects one fault at a time, measures it and brings the
run back: after each fault it restores what it broke, starts a new follow run if the last
one ended, and checks that the robot drives again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from benchmarks.reliability_parts import measure
from benchmarks.reliability_parts.gui import Flood, GuiClient
from benchmarks.reliability_parts.monitor import Monitor
from benchmarks.reliability_parts.procs import Child, Router
from benchmarks.reliability_parts.relay import MjpegRelay

KINDS = ("camera_restart", "frozen_frames", "router_restart", "perception_stall", "stop_flood")
FOLLOW_MAX_S = 7200.0
PATH_LEGS = 60
MOVED_M, MOVED_RAD = 0.02, 0.1  # the true robot drives again: this far, or this turn


@dataclass(frozen=True)
class Bounds:
    """Each fault's bound on the time to zero: the timeout of the check that applies."""

    frame_timeout_s: float  # safety.frame_timeout_s: no fresh frame (camera, frozen)
    link_watchdog_s: float  # devices.robot.watchdog_s: the loop stopped sending (stall)
    robot_timeout_s: float  # sim serve's own stop with no command (the router is down)

    def of(self, kind: str) -> float:
        return {
            "camera_restart": self.frame_timeout_s,
            "frozen_frames": self.frame_timeout_s,
            "router_restart": self.robot_timeout_s,
            "perception_stall": self.link_watchdog_s,
            "stop_flood": 0.0,
        }[kind]


@dataclass(frozen=True)
class Timing:
    hold_s: float = 3.0  # how long each fault lasts
    settle_s: float = 20.0  # at most this long for the robot to drive before a fault
    recover_s: float = 25.0  # after a fault, the robot must drive again within this
    flood_lead_s: float = 1.0  # the flood runs this long before the first STOP
    stop_every_s: float = 0.25  # further STOPs through the flood, for their answer times
    flood_workers: int = 12
    spin_frames: int = 20000  # the flood's spin where the page has no spin recording


@dataclass
class Rig:
    relay: MjpegRelay
    router: Router
    monitor: Monitor
    gui: GuiClient
    gui_child: Child
    stall_flag: Path
    image_wh: tuple[int, int]
    fence_px: list | None


@dataclass
class Run:
    """One follow run of the page: from its POST to its end (None while it runs)."""

    posted_s: float
    ended_s: float | None = None
    state: str = "running"
    message: str = ""


@dataclass
class Soak:
    rig: Rig
    bounds: Bounds
    timing: Timing
    t0_s: float = field(default_factory=time.monotonic)
    runs: list[Run] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    stalls: list[tuple[float, float]] = field(default_factory=list)
    stop_answers_ms: list[float] = field(default_factory=list)

    # --- the page's follow runs ---------------------------------------------------------

    def path_here(self, legs: int = PATH_LEGS) -> tuple[list, float]:
        """An out-and-back path from where the robot stands, as the operator draws it on
        the picture: (corners, the robot's size in pixels)."""
        truth = self.rig.monitor.latest_truth()
        if truth is None or truth["box_xyxy_px"] is None:
            raise RuntimeError("the robot is not in the camera's picture: no path to draw")
        u1, v1, u2, v2 = truth["box_xyxy_px"]
        size_px = math.sqrt((u2 - u1) * (v2 - v1))
        start = ((u1 + u2) / 2, (v1 + v2) / 2)
        corners = measure.out_and_back(
            start, truth["phi_image_rad"], size_px, self.rig.image_wh, self.rig.fence_px, legs
        )
        return corners, size_px

    def start_follow(self) -> None:
        """A new path from where the robot stands, then a follow run along it."""
        corners, size_px = self.path_here()
        self.rig.gui.put_path(corners, size_px)
        posted = time.monotonic()
        self.rig.gui.start_follow(FOLLOW_MAX_S)
        self.runs.append(Run(posted))

    def poll(self) -> bool:
        """Whether the last follow run still runs; notes its end when it has ended."""
        if not self.runs or self.runs[-1].ended_s is not None:
            return False
        step = self.rig.gui.step()
        if step is None or step["name"] != "follow" or step["state"] == "running":
            return step is not None
        run = self.runs[-1]
        run.ended_s = run.posted_s + float(step["elapsed_s"])  # the step's own clock
        run.state, run.message = step["state"], step["message"]
        return False

    def drive(self, timeout_s: float, restarts: int = 2) -> tuple[bool, int]:
        """Wait for the robot to drive, starting a follow run when none runs: (driving,
        runs started)."""
        started, deadline = 0, time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.poll() and started < restarts:
                self.start_follow()
                started += 1
            if self.rig.monitor.moving():
                return True, started
            time.sleep(0.1)
        return False, started

    def wait(self, seconds: float) -> None:
        """Sleep while noting the follow run's end."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.poll()
            time.sleep(min(0.2, max(0.0, end - time.monotonic())))

    # --- faults ---------------------------------------------------------------------------

    def fault(self, kind: str) -> dict:
        moving, started = self.drive(self.timing.settle_s)
        record: dict = {"kind": kind, "t_s": round(time.monotonic() - self.t0_s, 2)}
        record.update(bound_s=self.bounds.of(kind), hold_s=self.timing.hold_s)
        record["runs_started_before"] = started
        t_inject = getattr(self, f"_{kind}")(record)
        t_restored = time.monotonic()
        record["t_monotonic_s"] = round(t_inject, 3)  # the clock of monitor.npz
        record.update(self._zero(t_inject, t_restored))
        record.update(self._recover(t_restored))
        record["moving_before"] = moving
        self.faults.append(record)
        return record

    def _zero(self, t_inject: float, t_restored: float) -> dict:
        m = self.rig.monitor
        commands = m.command_array(since_s=t_inject - 5.0)
        until = t_inject + self.timing.hold_s
        zero_s, how = measure.zero_time(commands, t_inject, until, self.bounds.robot_timeout_s)
        before = commands[commands[:, 0] <= t_inject]
        if len(before):  # what the robot was doing when the fault began
            t, v_mps, omega_radps = before[-1]
            out_cmd = {"v_mps": v_mps, "omega_radps": omega_radps, "age_s": round(t_inject - t, 3)}
        else:
            out_cmd = None
        still = measure.standstill_time(m.truth_array(since_s=t_inject), t_inject)
        out: dict = {"fault_to_zero_s": None if zero_s is None else round(zero_s - t_inject, 3)}
        out["zero_by"], out["command_at_fault"] = how, out_cmd
        out["zero_held"] = zero_s is not None and not measure.moved_after(
            commands, zero_s, t_restored
        )
        out["standstill_s"] = None if still is None else round(still - t_inject, 3)
        return out

    def _recover(self, t_restored: float) -> dict:
        """Does the run go on? The robot drives again (commanded and truly moving)."""
        ended = self.runs[-1] if self.runs else None
        deadline, started = t_restored + self.timing.recover_s, 0
        m = self.rig.monitor
        while time.monotonic() < deadline:
            if not self.poll() and started < 2:
                self.start_follow()
                started += 1
            now = time.monotonic()
            commands = m.command_array(since_s=t_restored)
            dist_m, turn_rad = measure.true_motion(m.truth_array(t_restored), t_restored, now)
            if measure.moved_after(commands, t_restored, now) and (
                dist_m > MOVED_M or turn_rad > MOVED_RAD
            ):
                return {
                    "recovered": True,
                    "run_went_on": started == 0,  # the same run drove on, none was started
                    "recovery_s": round(now - t_restored, 2),
                    "runs_started_after": started,
                    "run_end": self._end_of(ended, started),
                }
            time.sleep(0.2)
        return {
            "recovered": False,
            "run_went_on": False,
            "recovery_s": None,
            "runs_started_after": started,
            "run_end": self._end_of(ended, started),
        }

    @staticmethod
    def _end_of(run: Run | None, started: int) -> str | None:
        """How the run the fault hit ended, when it did."""
        if run is None or run.ended_s is None or not started:
            return None
        return f"{run.state}: {run.message}"

    def _camera_restart(self, record: dict) -> float:
        t = time.monotonic()
        self.rig.relay.set_mode("cut")
        self.wait(self.timing.hold_s)
        self.rig.relay.set_mode("pass")
        return t

    def _frozen_frames(self, record: dict) -> float:
        t = time.monotonic()
        self.rig.relay.set_mode("freeze")
        self.wait(self.timing.hold_s)
        self.rig.relay.set_mode("pass")
        return t

    def _router_restart(self, record: dict) -> float:
        t = time.monotonic()
        self.rig.router.kill()
        self.wait(self.timing.hold_s)
        self.rig.router.start()
        record["router_down_s"] = round(time.monotonic() - t, 2)
        return t

    def _perception_stall(self, record: dict) -> float:
        t = time.monotonic()
        self.rig.stall_flag.touch()
        self.wait(self.timing.hold_s)
        self.rig.stall_flag.unlink()
        self.stalls.append((t, time.monotonic()))
        return t

    def _stop_flood(self, record: dict) -> float:
        """STOP once the robot drives under the flood (the flood alone may stop it: the
        loop starves), then STOP again every stop_every_s for their answer times."""
        tm = self.timing
        flood = Flood(self.rig.gui.url, self.rig.image_wh, tm.flood_workers, tm.spin_frames)
        answers, statuses = [], set()
        with flood:
            time.sleep(tm.flood_lead_s)
            lead_end = time.monotonic() + tm.settle_s
            while not self.rig.monitor.moving() and time.monotonic() < lead_end:
                time.sleep(0.02)
            record["moving_under_flood"] = self.rig.monitor.moving()
            first = None
            end = time.monotonic() + tm.hold_s
            while time.monotonic() < end:
                sent, answered, status = self.rig.gui.stop()
                first = sent if first is None else first
                answers.append(1000.0 * (answered - sent))
                statuses.add(status)
                time.sleep(tm.stop_every_s)
        self.stop_answers_ms += answers
        record["stop_answer_ms"] = [round(a, 1) for a in answers]
        record["stop_statuses"] = sorted(statuses)
        record["flood_requests"] = flood.statuses
        return first
