"""A step run from the page records what the hub's own link publishes: its repeats and
watchdog zeros too, not only what the step sent through its HubRobot."""

import threading
import time
from types import SimpleNamespace

from camservo.gui.hub import HubRobot
from camservo.io.recording import Recorder, Recording
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.types import Twist
from netutil import free_port


def test_a_recorder_listening_to_a_step_robot_hears_the_hub_links_repeats(tmp_path):
    zenoh = ZenohConfig(listen=[f"tcp/127.0.0.1:{free_port()}"])
    link = ZenohRobotLink(ZenohLinkConfig(zenoh=zenoh, repeat_hz=50, watchdog_s=0.15))
    hub = SimpleNamespace(robot=link, robot_lock=threading.Lock(), note_command=lambda *a: None)
    step_robot = HubRobot(hub, "follow")
    try:
        with Recorder(tmp_path / "rec") as rec:
            rec.listen(step_robot)
            step_robot.send(Twist(0.2, 0.0))
            time.sleep(0.4)
        assert link.published_listener is None  # the recording let go of the hub's link
    finally:
        link.close()
    with Recording(tmp_path / "rec") as back:
        whys = {c.why for c in back.published_commands()}
    assert {"send", "repeat", "watchdog"} <= whys
