"""The simulator as a service: a start cut short leaves no simulator running."""

import subprocess

import pytest

from camservo.deploy import devices
from camservo.sim.config import SimConfig


def test_a_ctrl_c_while_the_simulator_starts_ends_it(monkeypatch):
    started = []
    real_popen = subprocess.Popen

    def popen(*args, **kwargs):
        started.append(
            real_popen(["sleep", "60"], start_new_session=True, text=True, stdout=subprocess.PIPE)
        )
        return started[-1]

    def interrupted(self, ready_timeout_s):
        raise KeyboardInterrupt

    monkeypatch.setattr(devices.subprocess, "Popen", popen)
    monkeypatch.setattr(devices.SimService, "_wait_ready", interrupted)
    with pytest.raises(KeyboardInterrupt):
        devices.SimService(SimConfig())
    assert started and started[0].poll() is not None  # its own session: we ended it
