"""The follow loop end to end on a top-down world, and every safety fault stopping it."""

import dataclasses
import math
import os
import signal

import pytest

from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath, distance_to_path_px
from camservo.control.run import run_follow
from camservo.errors import CamservoError
from camservo.interrupt import StopRequest
from camservo.types import STOP, Box
from control.fakes import StuckStream, TopDownWorld, WorldCamera, WorldPerception, WorldRobot

PATH = ImagePath(image_wh=(400, 400), corners_px=[(50, 200), (300, 200), (300, 60)])
SAFETY = SafetyConfig()


# The safety tests see the network's own confidence: no heading filter in between.
NO_FILTER = FollowerConfig(heading_filter={"enabled": False})


def follow(
    world=None, camera=None, robot=None, perception=None, safety=SAFETY, cfg=NO_FILTER, **kw
):
    world = world or TopDownWorld()
    camera = camera or WorldCamera(world)
    robot = robot or WorldRobot(world)
    perception = perception or WorldPerception(world)
    follower = PathFollower(PATH, cfg, reference_size_px=30.0)
    steps = []
    summary = run_follow(camera, robot, perception, follower, safety, on_step=steps.append, **kw)
    return summary, world, steps, robot


def test_follows_the_path_to_the_last_corner_and_stops():
    summary, world, steps, robot = follow()
    assert summary.completed and summary.fault is None
    assert abs(world.u - 300) < 8 and abs(world.v - 60) < 8
    assert max(distance_to_path_px(PATH, s.pose.u_px, s.pose.v_px) for s in steps if s.pose) < 12
    # Stopped, and the link left open: whoever opened the devices closes them.
    assert world.sent[-1][1].is_zero and not robot.closed


def test_missed_detections_stop_the_robot_within_the_lost_timeout():
    world = TopDownWorld()
    summary, world, steps, _ = follow(world, perception=WorldPerception(world, blind=(3.0, 5.0)))
    during = [s.command for s in steps if 3.0 + SAFETY.lost_timeout_s + 0.1 <= s.t_s < 5.0]
    assert during and all(c.is_zero for c in during)
    assert summary.completed and summary.stops["robot lost"] > 0  # and it carried on after


def test_stale_frames_stop_the_robot_and_it_resumes_when_they_return():
    world = TopDownWorld()
    camera = WorldCamera(world, freeze=(3.0, 4.0))
    summary, world, steps, _ = follow(world, camera=camera)
    during = [s.command for s in steps if 3.0 + SAFETY.frame_timeout_s + 0.1 <= s.t_s < 4.0]
    assert during and all(c.is_zero for c in during)
    assert summary.completed and summary.stops["stale frame"] > 0


def test_stream_gone_for_good_gives_up_after_the_bound():
    world = TopDownWorld()
    camera = WorldCamera(world, freeze=(3.0, 1e9))
    summary, world, _, _ = follow(world, camera=camera, safety=SafetyConfig(give_up_s=2.0))
    assert not summary.completed and "gave up" in summary.fault
    assert world.t < 3.0 + 2.0 + 1.0 and world.sent[-1][1].is_zero


def test_low_heading_confidence_stops_the_robot():
    world = TopDownWorld()
    perception = WorldPerception(world, unsure=(3.0, 4.0))
    summary, _, steps, _ = follow(world, perception=perception)
    during = [s.command for s in steps if 3.0 + SAFETY.unsure_timeout_s + 0.1 <= s.t_s < 4.0]
    assert during and all(c.is_zero for c in during)
    assert summary.stops["low heading confidence"] > 0 and summary.completed


def test_a_lasting_doubt_turns_slowly_on_the_spot_then_gives_up():
    world = TopDownWorld()
    perception = WorldPerception(world, unsure=(3.0, 1e9))
    safety = SafetyConfig(give_up_s=4.0)
    summary, world, steps, _ = follow(world, perception=perception, safety=safety)
    stopped = [s.command for s in steps if 3.0 + 0.4 <= s.t_s < 3.0 + 0.3 + 1.0]
    turning = [s.command for s in steps if s.t_s >= 3.0 + 0.3 + 1.5]
    assert stopped and all(c.is_zero for c in stopped)
    assert turning and all(c.v_mps == 0 and c.omega_radps > 0 for c in turning[:-1])
    assert "gave up" in summary.fault and world.sent[-1][1].is_zero


class FlickeringPerception(WorldPerception):
    """From 3 s on, the heading is confident for one frame in every eight."""

    def observe(self, frame):
        pose = super().observe(frame)
        unsure = self.world.t >= 3.0 and round(self.world.t / self.world.dt) % 8 != 0
        return dataclasses.replace(pose, heading_confidence=0.1) if unsure else pose


def test_a_flickering_doubt_is_no_recovery_and_still_gives_up():
    world = TopDownWorld()
    safety = SafetyConfig(give_up_s=4.0)
    summary, _, steps, _ = follow(world, perception=FlickeringPerception(world), safety=safety)
    assert "gave up" in summary.fault and not summary.completed
    # Half of each 0.8 s cycle is a fault (the rest: the confident frame and the 0.3 s an
    # unsure heading is held), so 4 s of faults take 8 s; a reset on every confident frame
    # would have run to the 600 s limit.
    assert steps[-1].t_s < 3.0 + 2 * 4.0 + 0.5


class TwoDoubts(WorldPerception):
    """Unsure headings from 3.0 to 5.0 s and again from 8.0 to 10.0 s."""

    def observe(self, frame):
        pose = super().observe(frame)
        unsure = 3.0 <= self.world.t < 5.0 or 8.0 <= self.world.t < 10.0
        return dataclasses.replace(pose, heading_confidence=0.1) if unsure else pose


def test_a_recovery_that_lasts_resets_the_give_up_count():
    world = TopDownWorld()
    safety = SafetyConfig(give_up_s=3.0, unsure_turn_omega_radps=0.0)
    summary, _, steps, _ = follow(world, perception=TwoDoubts(world), safety=safety)
    assert summary.completed, summary.fault  # 2 + 2 s of doubt, but 3 s of motion between
    assert any(s.reason for s in steps if s.t_s > 8.5)


def test_one_unsure_frame_holds_the_command_instead_of_stopping():
    world = TopDownWorld()
    perception = WorldPerception(world, unsure=(3.0, 3.15))
    summary, _, steps, _ = follow(world, perception=perception)
    held = [s for s in steps if 3.0 <= s.t_s < 3.15]
    before = [s for s in steps if s.t_s < 3.0][-1]
    assert held and all(s.command == before.command and not s.command.is_zero for s in held)
    assert "low heading confidence" not in summary.stops


def test_leaving_the_corridor_stops_for_good():
    world = TopDownWorld(u=50, v=320)  # four robot sizes below the path
    summary, world, steps, _ = follow(world)
    assert "left the corridor" in summary.fault and not summary.completed
    assert all(s.command.is_zero for s in steps) and world.sent[-1][1].is_zero


class PasserByTakenForTheRobot(WorldPerception):
    """From 3.0 to 3.3 s the detector's box is a person 4 robot sizes above the path."""

    def observe(self, frame):
        pose = super().observe(frame)
        if not 3.0 <= self.world.t < 3.3:
            return pose
        box = Box(pose.u_px - 15, 65.0, pose.u_px + 15, 95.0)
        return dataclasses.replace(pose, v_px=80.0, box=box)


def test_a_passer_by_taken_for_the_robot_for_a_moment_stops_it_but_ends_nothing():
    world = TopDownWorld()
    summary, _, steps, _ = follow(world, perception=PasserByTakenForTheRobot(world))
    during = [s for s in steps if 3.0 <= s.t_s < 3.3]
    assert during and all(s.command.is_zero for s in during)  # never steered by that box
    assert summary.completed, summary.fault
    assert summary.stops["off the corridor"] == len(during)


def test_a_box_that_stays_off_the_corridor_latches_after_corridor_latch_s():
    world = TopDownWorld(u=50, v=320)
    safety = SafetyConfig(corridor_latch_s=0.8)
    summary, _, steps, _ = follow(world, safety=safety)
    assert "left the corridor" in summary.fault
    assert 0.8 <= steps[-1].t_s - steps[0].t_s < 0.8 + 0.2


class Blocked(TopDownWorld):
    """The robot hits something at 3 s: commands reach it, but it no longer moves."""

    def advance(self):
        if self.t < 3.0:
            return super().advance()
        self.t += self.dt


class LatchedOnAChair(WorldPerception):
    """From 3 s on the detector reports a chair beside the path instead of the robot."""

    def observe(self, frame):
        pose = super().observe(frame)
        if self.world.t < 3.0:
            return pose
        box = Box(200.0, 190.0, 230.0, 220.0)
        return dataclasses.replace(pose, u_px=215.0, v_px=205.0, box=box)


def test_a_blocked_robot_stops_for_good():
    world = Blocked()
    summary, world, steps, _ = follow(world)
    assert "stalled" in summary.fault and not summary.completed
    # 0.4 m of commanded travel at 0.2 m/s
    assert steps[-1].t_s <= 3.0 + SAFETY.stall_travel_m / 0.2 + 0.3 and world.sent[-1][1].is_zero


def test_a_box_latched_on_something_else_stops_for_good():
    # The follower slows to a crawl as its heading and the false box disagree; a crawl is
    # still travel, and it adds up.
    world = TopDownWorld()
    summary, world, steps, _ = follow(world, perception=LatchedOnAChair(world))
    assert "stalled" in summary.fault and not summary.completed
    assert steps[-1].t_s <= 20.0 and world.sent[-1][1].is_zero


def test_turning_on_the_spot_is_no_stall_and_the_check_turns_off():
    # Unsure from 3 to 9 s: standing, then turning on the spot, while the box stays put.
    world = TopDownWorld()
    safety = SafetyConfig(give_up_s=30.0)
    unsure = WorldPerception(world, unsure=(3.0, 9.0))
    summary, _, _, _ = follow(world, perception=unsure, safety=safety)
    assert summary.completed, summary.fault
    off = SafetyConfig(stall_box_widths=0.0)
    summary, _, _, _ = follow(Blocked(), safety=off, max_duration_s=8.0)
    assert "did not reach the last corner" in summary.fault


def test_link_failure_ends_the_run_with_the_reason():
    world = TopDownWorld()
    summary, world, _, _ = follow(world, robot=WorldRobot(world, fail_from_s=2.0))
    assert "robot link failed" in summary.fault
    assert world.cmd.is_zero  # the loop's last word to the robot was zero


def follow_until(world, t_s, act, **kw):
    """Follow in world; at t_s, act() once (a stop request, a signal)."""
    acted = []

    def on_step(step):
        if step.t_s >= t_s and not acted:
            acted.append(step.t_s)
            act()

    follower = PathFollower(PATH, FollowerConfig(), reference_size_px=30.0)
    camera, robot, perception = WorldCamera(world), WorldRobot(world), WorldPerception(world)
    return run_follow(camera, robot, perception, follower, SAFETY, on_step=on_step, **kw)


def test_stop_request_stops_within_one_frame():
    world, request = TopDownWorld(), StopRequest()
    summary = follow_until(world, 2.0, request.request, stop_request=request)
    assert summary.interrupted and not summary.completed
    assert world.t <= 2.0 + world.dt + 1e-9 and world.sent[-1][1].is_zero


def test_ctrl_c_stops_the_robot():
    world = TopDownWorld()
    summary = follow_until(world, 1.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    assert summary.interrupted and world.sent[-1][1].is_zero
    assert world.t <= 1.5 + 2 * world.dt


class BiasedHeading(WorldPerception):
    """The heading estimate reads 8 degrees clockwise of the truth, as the network did on
    office_1's segment away from the camera."""

    def observe(self, frame):
        pose = super().observe(frame)
        return dataclasses.replace(pose, phi_rad=pose.phi_rad - math.radians(8))


def offset_at_end_of_first_segment_px(cfg):
    world = TopDownWorld(u=50.0, v=200.0)
    follower = PathFollower(PATH, cfg, reference_size_px=30.0)
    steps = []
    run_follow(
        WorldCamera(world),
        WorldRobot(world),
        BiasedHeading(world),
        follower,
        SAFETY,
        on_step=steps.append,
    )
    late = [s.pose for s in steps if s.pose and s.mode == "follow" and 230 < s.pose.u_px < 290]
    return max(abs(p.v_px - 200.0) for p in late)


def test_the_integral_term_removes_the_offset_a_biased_heading_leaves():
    pd_only = offset_at_end_of_first_segment_px(NO_FILTER.model_copy(update={"k_cross_i": 0.0}))
    pid = offset_at_end_of_first_segment_px(NO_FILTER)
    # PD alone settles k_heading / k_cross x 8 degrees = 0.05 sizes = 1.6 px off the line.
    assert pd_only > 1.2 and pid < 0.2 * pd_only


def test_a_path_drawn_on_another_picture_is_refused_before_the_robot_moves():
    world = TopDownWorld()
    camera = WorldCamera(world, image_wh=(320, 240))
    with pytest.raises(CamservoError, match="drawn on a 400x400 picture; the camera's is 320x240"):
        follow(world, camera=camera)
    assert all(twist.is_zero for _, twist in world.sent)


def test_a_stuck_stream_stops_the_robot_and_it_resumes_when_pictures_change():
    world = TopDownWorld()
    summary, world, steps, _ = follow(world, camera=StuckStream(world))
    during = [s.command for s in steps if 3.0 + SAFETY.frame_timeout_s + 0.1 <= s.t_s < 4.5]
    assert during and all(c.is_zero for c in during)
    assert summary.completed and summary.stops["frozen picture"] > 0


class CutOffRobot(WorldRobot):
    """A robot whose link has no receiver from cut_s to back_s (a router restarting):
    nothing it is sent arrives, and its own timeout has stopped it."""

    def __init__(self, world, cut=(3.0, 6.0)):
        super().__init__(world)
        self.cut = cut

    @property
    def reachable(self):
        return not self.cut[0] <= self.world.t < self.cut[1]

    def send(self, twist):
        if not self.reachable:
            self.world.cmd = STOP
            return twist
        return super().send(twist)


def test_a_robot_cut_off_is_a_fault_that_clears_and_its_silence_is_no_stall():
    world = TopDownWorld()
    summary, world, steps, _ = follow(world, robot=CutOffRobot(world))
    during = [s.command for s in steps if 3.0 <= s.t_s < 6.0]
    assert during and all(c.is_zero for c in during)
    # Three seconds of commands nobody got are no travel: the stall latch stays off.
    assert summary.completed and summary.stops["robot link down"] > 0
    assert "stalled" not in summary.stops
