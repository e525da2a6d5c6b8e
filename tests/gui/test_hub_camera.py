"""A step's camera on the page is the hub's: it says what the hub's camera can do."""

import pytest

from camservo.gui.config import GuiConfig
from camservo.gui.hub import Hub, HubCamera, HubRobot
from gui.kit import FakeCamera, FakeRobot


@pytest.mark.parametrize("repeats", [False, True])
def test_a_steps_camera_repeats_pictures_as_the_hubs_camera_does(repeats):
    camera = FakeCamera()
    camera.repeats_pictures = repeats  # a stream that can stick, or a renderer
    hub = Hub(camera, FakeRobot(), GuiConfig())
    try:
        assert HubCamera(hub, HubRobot(hub, "step")).repeats_pictures is repeats
    finally:
        hub.close()
