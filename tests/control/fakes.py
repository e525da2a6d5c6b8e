"""A top-down image world for control tests: the camera sees a unicycle, 1 px per cm."""

import dataclasses
import math

import numpy as np

from camservo.io.base import FrameSource, RobotLink
from camservo.types import STOP, Box, Frame, RobotPose

PX_PER_M = 100.0
SIZE_PX = 30.0


class TopDownWorld:
    def __init__(self, u=50.0, v=200.0, phi=0.0, dt=0.1):
        self.u, self.v, self.phi, self.t, self.dt = u, v, phi, 0.0, dt
        self.cmd = STOP
        self.sent = []  # (t, twist) as the robot received them

    def advance(self):
        # Positive omega turns counter-clockwise seen from above: phi grows on screen too.
        self.phi = (self.phi + self.cmd.omega_radps * self.dt) % (2 * math.pi)
        step = self.cmd.v_mps * self.dt * PX_PER_M
        self.u += step * math.cos(self.phi)
        self.v -= step * math.sin(self.phi)
        self.t += self.dt

    def pose(self, confidence=0.9):
        h = SIZE_PX / 2
        box = Box(self.u - h, self.v - h, self.u + h, self.v + h)
        return RobotPose(self.u, self.v, self.phi, box, self.t, 0.9, confidence)


class WorldCamera(FrameSource):
    """Each read advances the world one step; freeze_from_s on, the frames stop coming."""

    def __init__(self, world, max_frames=2000, freeze=(None, None), image_wh=(400, 400)):
        self.world, self.max_frames, self.freeze = world, max_frames, freeze
        self.count = 0
        # The picture the paths are drawn on; one blank image serves every frame.
        self.image = np.zeros((image_wh[1], image_wh[0], 3), np.uint8)

    def read_within(self, timeout_s):
        if self.count >= self.max_frames:
            raise StopIteration
        self.count += 1
        self.world.advance()
        lo, hi = self.freeze
        if lo is not None and lo <= self.world.t < hi:
            return None
        return Frame(self.image, self.world.t, self.count)

    def read(self):
        return self.read_within(1.0)

    def now_s(self):
        return self.world.t


class WorldRobot(RobotLink):
    def __init__(self, world, fail_from_s=None):
        self.world, self.fail_from_s = world, fail_from_s
        self.closed = False

    def send(self, twist):
        if self.fail_from_s is not None and self.world.t >= self.fail_from_s and not twist.is_zero:
            raise OSError("link down")
        self.world.cmd = twist
        self.world.sent.append((self.world.t, twist))
        return twist

    def close(self):
        self.closed = True
        self.world.cmd = STOP
        self.world.sent.append((self.world.t, STOP))


class WorldPerception:
    """Sees the true pose, except in the blind window or with a low confidence window."""

    def __init__(self, world, blind=(None, None), unsure=(None, None)):
        self.world, self.blind, self.unsure = world, blind, unsure

    def observe(self, frame):
        t = self.world.t
        if self.blind[0] is not None and self.blind[0] <= t < self.blind[1]:
            return None
        conf = 0.1 if self.unsure[0] is not None and self.unsure[0] <= t < self.unsure[1] else 0.9
        return self.world.pose(conf)


class StuckStream(WorldCamera):
    """A stream that can repeat its picture: each frame differs (one pixel of sensor
    noise) except from stuck_s to unstuck_s, when it repeats the picture it had."""

    repeats_pictures = True

    def __init__(self, world, stuck=(3.0, 4.5)):
        super().__init__(world)
        self.stuck, self.last = stuck, self.image.copy()

    def read_within(self, timeout_s):
        frame = super().read_within(timeout_s)
        lo, hi = self.stuck
        if not lo <= self.world.t < hi:
            self.last = self.image.copy()
            self.last[0, self.count % 400] = 255
        return dataclasses.replace(frame, image_bgr=self.last)
