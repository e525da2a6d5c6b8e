import itertools
import threading
import time

import cv2
import numpy as np
import pytest

from camservo.errors import CamservoError
from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.mjpeg import MjpegServer


def numbered(i, w=96, h=72):
    img = np.full((h, w, 3), 40, np.uint8)
    cv2.putText(img, str(i), (5, 50), cv2.FONT_HERSHEY_SIMPLEX, 1.5, (255, 255, 255), 3)
    return img


def write_video(path, n, fps=50.0):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (96, 72))
    for i in range(n):
        out.write(numbered(i))
    out.release()


def test_video_file_plays_and_ends(tmp_path):
    write_video(tmp_path / "v.avi", 20)
    with OpenCvCamera(CameraConfig(source=str(tmp_path / "v.avi"))) as cam:
        frames = list(cam)
    assert 15 <= len(frames) <= 20  # at 50 fps a quick reader sees nearly all
    assert [f.index for f in frames] == sorted(f.index for f in frames)
    assert all(b.t_s > a.t_s for a, b in itertools.pairwise(frames))
    assert frames[0].image_bgr.shape == (72, 96, 3)


def test_slow_reader_gets_the_newest_frame_and_drops_are_counted(tmp_path):
    write_video(tmp_path / "v.avi", 40, fps=40.0)
    with OpenCvCamera(CameraConfig(source=str(tmp_path / "v.avi"))) as cam:
        first = cam.read()
        time.sleep(0.3)  # about 12 frames go by
        later = cam.read()
    assert later.index - first.index >= 8
    assert cam.dropped >= 7


@pytest.mark.parametrize(
    ("source", "match"),
    [("/no/such/video.mp4", "does not exist"), ("99", "camera '99' cannot be opened")],
)
def test_sources_that_do_not_open(source, match):
    with pytest.raises(CamservoError, match=match):
        OpenCvCamera(CameraConfig(source=source))


def test_a_file_that_is_not_video(tmp_path):
    bad = tmp_path / "notes.mp4"
    bad.write_text("just text")
    with pytest.raises(CamservoError, match="is not a video"):
        OpenCvCamera(CameraConfig(source=str(bad)))


class Streamer:
    """An MJPEG server fed at a steady rate, as an IP camera would be."""

    def __init__(self, port=0, fps=30.0):
        self.server = MjpegServer(port=port)
        self.running = True
        self.thread = threading.Thread(target=self._feed, args=(fps,), daemon=True)
        self.thread.start()

    def _feed(self, fps):
        i = 0
        while self.running:
            self.server.publish(numbered(i))
            i += 1
            time.sleep(1 / fps)

    def close(self):
        self.running = False
        self.thread.join()
        self.server.close()


def test_http_mjpeg_stream_reconnects_after_it_drops():
    streamer = Streamer()
    port = streamer.server.port
    cam = OpenCvCamera(CameraConfig(source=streamer.server.url, give_up_s=10.0, backoff_s=0.1))
    try:
        assert cam.read().image_bgr.shape == (72, 96, 3)
        time.sleep(1.0)  # the rate needs more than 0.5 s of frames
        assert 15 < cam.rate_hz < 45
        streamer.close()  # the camera goes away ...
        time.sleep(0.5)
        streamer = Streamer(port=port)  # ... and comes back on the same address
        deadline = time.monotonic() + 8
        while cam.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert cam.reconnects >= 1
        assert cam.read().image_bgr.shape == (72, 96, 3)
    finally:
        cam.close()
        streamer.close()


def test_a_stream_that_stops_for_good_fails_reading_in_one_line():
    streamer = Streamer()
    cam = OpenCvCamera(CameraConfig(source=streamer.server.url, give_up_s=0.8, backoff_s=0.1))
    try:
        cam.read()
        streamer.close()
        time.sleep(0.3)
        with pytest.raises(CamservoError, match=r"no frame for 0.8 s \(stream stopped\)"):
            for _ in range(100):
                cam.read()
    finally:
        cam.close()
