"""Every command a robot link publishes reaches the recording: the loop's sends, the
Zenoh link's 10 Hz repeats, its watchdog zeros and stops, and the simulator's commands."""

from __future__ import annotations

import time

from camservo.io.base import RobotLink
from camservo.io.recording import PublishedCommand, Recorder, Recording
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.sim.config import SimConfig
from camservo.sim.devices import SimRobot
from camservo.sim.world import Simulation
from camservo.types import STOP, Twist
from netutil import free_port


def zenoh_link(**kwargs) -> ZenohRobotLink:
    """A link with nobody listening: it publishes all the same."""
    zenoh = ZenohConfig(listen=[f"tcp/127.0.0.1:{free_port()}"])
    return ZenohRobotLink(ZenohLinkConfig(zenoh=zenoh, **kwargs))


def test_repeats_watchdog_zeros_and_stops_are_recorded(tmp_path):
    path = tmp_path / "rec"
    with zenoh_link(repeat_hz=50, watchdog_s=0.15) as link:
        with Recorder(path) as rec:
            with link._lock:  # no repeat between the count and the listening
                rec.listen(link)
                sent_before = link.sent_count
            before_ns = time.time_ns()
            link.send(Twist(0.3, 0.5))
            time.sleep(0.4)  # repeats, then the watchdog's zero, then its repeats
            link.stop()
            with link._lock:  # no repeat between the count and the end of the recording
                sent_count = link.sent_count
                rec.close()
        link.send(Twist(0.1, 0.0))  # after the recording: not recorded, and no error
    with Recording(path) as back:
        got = back.published_commands()
        offset_ns = back.clock_offset_ns
    assert len(got) == sent_count - sent_before  # every publish while listened to, none twice
    idle = got[: [c.why for c in got].index("send")]  # the link repeats zero from the start
    assert all(c.why == "repeat" and c.twist == STOP for c in idle)
    got = got[len(idle) :]
    whys = [c.why for c in got]
    assert whys[0] == "send" and got[0].twist == Twist(0.3, 0.5)
    stopped = whys.index("stop")
    assert got[stopped].twist == STOP and set(whys[stopped + 1 :]) <= {"repeat"}
    repeats = [c for c in got if c.why == "repeat" and not c.twist.is_zero]
    zeros = [c for c in got if c.why == "watchdog"]
    assert len(repeats) >= 3 and all(c.twist == Twist(0.3, 0.5) for c in repeats)
    assert zeros and all(c.twist == STOP for c in zeros)
    assert whys.index("watchdog") > whys.index("repeat")
    times = [c.t_s for c in got]
    assert times == sorted(times)
    # Stamped as on the wire: the wall clock, less the recording's offset.
    assert abs(times[0] * 1e9 + offset_ns - before_ns) < 50_000_000


def test_the_simulated_link_reports_its_commands_on_the_sim_clock(tmp_path):
    sim = Simulation(SimConfig())
    try:
        with Recorder(tmp_path / "sim", clock_s=sim.now_s) as rec, SimRobot(sim) as robot:
            rec.listen(robot)
            robot.send(Twist(0.2, 0.0))
            sim.advance_to(0.5)
            robot.stop()
    finally:
        sim.close()
    with Recording(tmp_path / "sim") as back:
        got = back.published_commands()
    assert got == [
        PublishedCommand(0.0, Twist(0.2, 0.0), "send"),
        PublishedCommand(0.5, STOP, "stop"),
        PublishedCommand(0.5, STOP, "stop"),  # closing the link stops it once more
    ]


class Failing(RobotLink):
    sent = 0

    def send(self, twist: Twist) -> Twist:
        self.sent += 1
        self._report_published(time.time_ns(), twist, "send")
        return twist


def test_a_failing_listener_never_stops_the_link():
    link = Failing()

    def listener(*_):
        raise OSError("disk full")

    link.published_listener = listener
    assert link.send(Twist(0.1, 0.0)) == Twist(0.1, 0.0)
    assert link.stop() == STOP and link.sent == 2
