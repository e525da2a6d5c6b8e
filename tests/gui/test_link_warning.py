"""`camservo gui` says, before it serves, what opening the devices warned of: a robot
link that no subscriber matches."""

import pytest

from camservo.errors import CamservoError
from camservo.events import Message
from camservo.gui import server


def test_the_page_prints_the_devices_warning_before_it_serves(tmp_path, monkeypatch):
    (tmp_path / "deployment.yaml").write_text("devices: {kind: real, camera: {source: '0'}}\n")

    def opened(cfg, events, operator=None):
        events(Message("devices", "nothing subscribes to 'cmd_vel'", "warn"))
        events(Message("devices", "camera open"))
        raise CamservoError("no camera here")

    monkeypatch.setattr(server, "open_devices", opened)
    said: list[str] = []
    with pytest.raises(CamservoError, match="no camera here"):
        server.run_gui(tmp_path, say=said.append)
    assert said == [
        "camservo gui: warning: nothing subscribes to 'cmd_vel'",
        "camservo gui: camera open",
    ]
