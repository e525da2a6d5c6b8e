"""The spin step on any camera and robot: spans, stops, and what survives a fault."""

import math
import os
import signal

import pytest

from camservo.config import load_json
from camservo.errors import CamservoError
from camservo.events import Message, Result
from camservo.io.devices import Devices, TimedOperator
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths
from camservo.spin.config import SpinConfig
from camservo.spin.procedure import spin
from camservo.spin.schema import SPINS_FILE, SpinSession
from control.fakes import TopDownWorld, WorldCamera, WorldRobot

CFG = SpinConfig(places=2, turns=1, omega_radps=1.5, settle_s=0.3)
ONE_TURN_S = 2 * math.pi / 1.5


class ScriptedOperator(TimedOperator):
    """Timed spins, but only `places` places before saying it is done."""

    def __init__(self, spin_s, places):
        super().__init__(spin_s)
        self.places = places

    def robot_placed(self, place, places):
        return place < self.places


def record(tmp_path, world, operator, camera=None, events=None):
    deploy = DeploymentPaths(tmp_path)
    devices = Devices(camera or WorldCamera(world), WorldRobot(world), operator)
    result = spin(deploy, devices, CFG, events or (lambda e: None))
    return result.session, result.interrupted


def test_each_spin_is_one_span_of_turning_between_still_moments(tmp_path):
    world = TopDownWorld()
    out = DeploymentPaths(tmp_path).spin_recording
    events = []
    session, interrupted = record(tmp_path, world, TimedOperator(ONE_TURN_S), events=events.append)
    assert not interrupted and len(session.spins) == 2
    with Recording(out) as rec:
        commands = [twist for _, twist in rec.commands()]
        assert len(rec) >= 2 * (ONE_TURN_S + 2 * CFG.settle_s) / world.dt
    for span in session.spins:
        turning = commands[span.first_frame : span.last_frame]
        assert all(t.omega_radps == CFG.omega_radps for t in turning)
        assert commands[span.first_frame - 1].is_zero and commands[span.last_frame + 1].is_zero
        assert span.t_last_s - span.t_first_s == pytest.approx(ONE_TURN_S, abs=world.dt)
    assert commands[-1].is_zero and world.cmd.is_zero
    assert load_json(out / SPINS_FILE, SpinSession, "spins") == session
    # A person draws the boxes: the step says where, and ends with its figures.
    assert any(isinstance(e, Message) and "annotations.json" in e.text for e in events)
    assert isinstance(events[-1], Result) and events[-1].figures["spins"] == 2


def test_the_operator_can_finish_early(tmp_path):
    world = TopDownWorld()
    session, _ = record(tmp_path, world, ScriptedOperator(1.0, 1))
    assert len(session.spins) == 1


def test_a_camera_stall_stops_the_robot_and_keeps_the_finished_spins(tmp_path):
    world = TopDownWorld()
    stall_from_s = ONE_TURN_S + 2 * CFG.settle_s + 1.5  # in the second spin
    camera = WorldCamera(world, freeze=(stall_from_s, 1e9))
    out = DeploymentPaths(tmp_path).spin_recording
    with pytest.raises(CamservoError, match="camera: no frame"):
        record(tmp_path, world, TimedOperator(ONE_TURN_S), camera)
    assert world.cmd.is_zero
    kept = load_json(out / SPINS_FILE, SpinSession, "spins")
    assert len(kept.spins) == 1


def test_a_spin_that_never_ends_is_a_fault_that_stops_the_robot(tmp_path):
    world = TopDownWorld()
    never = TimedOperator(1e9)
    with pytest.raises(CamservoError, match="still turning"):
        record(tmp_path, world, never)
    assert world.cmd.is_zero
    assert world.t < 3.5 * ONE_TURN_S + 1.0


def test_an_existing_recording_is_never_overwritten(tmp_path):
    DeploymentPaths(tmp_path).spin_recording.mkdir(parents=True)
    world = TopDownWorld()
    with pytest.raises(CamservoError, match="already exists"):
        record(tmp_path, world, TimedOperator(1.0))


@pytest.mark.parametrize("spin_s", [0.0, -1.0, float("nan"), float("inf")])
def test_a_timed_operator_needs_a_positive_finite_time(spin_s):
    with pytest.raises(CamservoError, match="spin time"):
        TimedOperator(spin_s)


def test_a_spin_said_done_on_its_first_frames_is_left_out_and_spins_json_still_loads(tmp_path):
    world = TopDownWorld()
    events = []
    session, _ = record(tmp_path, world, TimedOperator(1e-6), events=events.append)
    assert session.spins == []
    assert any(isinstance(e, Message) and "ended at once: left out" in e.text for e in events)
    out = DeploymentPaths(tmp_path).spin_recording
    assert load_json(out / SPINS_FILE, SpinSession, "spins") == session
    assert world.cmd.is_zero


class SignallingCamera(WorldCamera):
    """Sends this process SIGTERM once the world reaches at_s, as systemctl stop would."""

    def __init__(self, world, at_s):
        super().__init__(world)
        self.at_s, self.sent_at_frame = at_s, None

    def read_within(self, timeout_s):
        frame = super().read_within(timeout_s)
        if self.sent_at_frame is None and self.world.t >= self.at_s:
            self.sent_at_frame = self.count
            os.kill(os.getpid(), signal.SIGTERM)
        return frame


def test_sigterm_mid_spin_stops_the_robot_at_once_and_leaves_that_spin_out(tmp_path):
    world = TopDownWorld()
    camera = SignallingCamera(world, ONE_TURN_S + 2 * CFG.settle_s + 1.0)  # in spin 2
    out = DeploymentPaths(tmp_path).spin_recording
    session, interrupted = record(tmp_path, world, TimedOperator(ONE_TURN_S), camera)
    assert interrupted and len(session.spins) == 1
    with Recording(out) as rec:
        commands = [twist for _, twist in rec.commands()]
    # The frame that brought the signal may still be answered by the turn; none after it.
    assert all(t.is_zero for t in commands[camera.sent_at_frame :])
    assert world.cmd.is_zero
    assert load_json(out / SPINS_FILE, SpinSession, "spins") == session
