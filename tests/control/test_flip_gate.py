"""The flip gate: a sudden confident flip is never steered by, a real turn always is."""

import dataclasses
import math

import pytest

from camservo.control.config import FollowerConfig
from camservo.control.flip_gate import FlipGate, FlipGateConfig
from camservo.types import Box, RobotPose, Twist
from control.fakes import TopDownWorld, WorldPerception
from control.test_run import follow

BOX = Box(90, 90, 110, 110)


def pose(phi_rad, t_s, confidence=0.9):
    return RobotPose(100.0, 100.0, phi_rad % (2 * math.pi), BOX, t_s, 0.9, confidence)


def test_a_single_confident_flip_is_held_and_the_headings_around_it_pass_untouched():
    gate = FlipGate(FlipGateConfig(), 0.5)
    phis = [0.1, 0.12, 0.1 + math.pi, 0.11, 0.1]
    out = [gate.observe(pose(p, 0.1 * k), 0.1 * k) for k, p in enumerate(phis)]
    assert [o.heading_confidence for o in out] == [0.9, 0.9, 0.0, 0.9, 0.9]
    assert [o.phi_rad for o in out] == pytest.approx([p % (2 * math.pi) for p in phis])


def test_a_commanded_turn_is_followed_however_far_it_goes():
    gate = FlipGate(FlipGateConfig(), 0.5)
    gate.observe(pose(0.0, 0.0), 0.0)
    for k in range(1, 40):  # 1 rad/s for 4 s: 229 degrees, the network reading it
        gate.commanded(Twist(0.0, 1.0))
        t = 0.1 * k
        assert gate.observe(pose(t * 0.9, t), t).heading_confidence == 0.9  # 10 % less turn
    assert gate.held == 0


def test_a_flip_kept_up_consistently_is_believed_after_confirm_s():
    gate = FlipGate(FlipGateConfig(confirm_s=1.0), 0.5)
    gate.observe(pose(0.0, 0.0), 0.0)
    held = [gate.observe(pose(math.pi, 0.1 * k), 0.1 * k).heading_confidence for k in range(1, 15)]
    assert held[:10] == [0.0] * 10  # 0.1 to 1.0 s: held
    assert held[10:] == [0.9] * 4  # from 1.1 s on: 1.0 s of the same reading, believed


def test_a_gap_breaks_a_disagreement_so_it_must_start_over():
    gate = FlipGate(FlipGateConfig(confirm_s=1.0), 0.5)
    gate.observe(pose(0.0, 0.0), 0.0)
    for k in range(1, 8):
        gate.observe(pose(math.pi, 0.1 * k), 0.1 * k)
    gate.observe(None, 0.8)  # the robot not seen for a frame
    gate.observe(pose(math.pi, 0.3, confidence=0.2), 0.9)  # an unsure one
    later = [
        gate.observe(pose(math.pi, 0.1 * k), 0.1 * k).heading_confidence for k in range(10, 16)
    ]
    assert later == [0.0] * 6  # 1.0 to 1.5 s: only 0.5 s of it since the gap


def test_switched_off_it_passes_every_heading():
    gate = FlipGate(FlipGateConfig(enabled=False), 0.5)
    gate.observe(pose(0.0, 0.0), 0.0)
    assert gate.observe(pose(math.pi, 0.1), 0.1).heading_confidence == 0.9


class FlipsNowAndThen(WorldPerception):
    """The true pose, but a confident front/back flip on one frame in every 15."""

    def __init__(self, world):
        super().__init__(world)
        self.frames = 0

    def observe(self, frame):
        out = super().observe(frame)
        self.frames += 1
        if self.frames % 15 != 7:
            return out
        return dataclasses.replace(out, phi_rad=(out.phi_rad + math.pi) % (2 * math.pi))


@pytest.mark.parametrize("gated", [True, False])
def test_in_the_loop_a_flip_is_steered_by_only_without_the_gate(gated):
    world = TopDownWorld()
    cfg = FollowerConfig(heading_filter={"enabled": False}, flip_gate={"enabled": gated})
    summary, _, steps, _ = follow(world, perception=FlipsNowAndThen(world), cfg=cfg)
    assert summary.completed, summary.fault
    flipped = [k for k, s in enumerate(steps) if s.pose is not None and k % 15 == 6]
    changed = [k for k in flipped if steps[k].command != steps[k - 1].command]
    if gated:
        assert flipped and not changed  # the last command held through each flip
    else:
        assert changed
