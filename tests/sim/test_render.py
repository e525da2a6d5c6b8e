import numpy as np
import pytest

from camservo.sim.config import OtherRobotConfig, PasserByConfig
from camservo.sim.render import StillCameraRenderer
from camservo.types import Twist

# Off-axis windows sample the same pixel centres as the whole frame; a few texels and
# triangle edges round the other way.
MAX_DIFFERING_FRACTION = 0.003


def _drive(sims, n_frames: int):
    """The same commands to every sim; their renders, frame by frame."""
    out = []
    for i in range(n_frames):
        twist = Twist(0.4, 1.2 if i % 6 < 3 else -0.9)
        out.append([(sim.command(twist), sim.capture()[1])[1] for sim in sims])
    return out


def _differing_fraction(a: np.ndarray, b: np.ndarray) -> float:
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 3).mean())


@pytest.mark.parametrize(
    ("room", "robot"),
    [
        ("office_1", "turtlebot2"),
        ("workshop", "husky"),
        ("office_2", "longbot"),
        ("meeting_room", "minibot"),
    ],
)
def test_windows_give_the_frames_of_whole_renders(make_sim, room, robot):
    kwargs = {"room": room, "robot": robot, "seed": 4}
    windows, whole = make_sim(**kwargs), make_sim(**kwargs, render_windows=False)
    for got, want in _drive([windows, whole], 12):
        assert _differing_fraction(got.image_bgr, want.image_bgr) <= MAX_DIFFERING_FRACTION
        assert got.truth == want.truth


def test_windows_follow_several_robots_and_a_passer_by(make_sim):
    kwargs = {
        "room": "office_1",
        "seed": 2,
        "others": [OtherRobotConfig(name="robot2", robot="longbot", start_xy_m=(2.4, 4.2))],
        "passer_by": PasserByConfig(at_s=0.2, stand_s=0.5),
    }
    windows, whole = make_sim(**kwargs), make_sim(**kwargs, render_windows=False)
    crossed = False
    for got, want in _drive([windows, whole], 20):
        crossed |= windows.crossing is not None
        assert _differing_fraction(got.image_bgr, want.image_bgr) <= MAX_DIFFERING_FRACTION
        assert got.truths == want.truths
    assert crossed


def test_a_body_whose_bounds_are_too_small_is_still_drawn_whole(make_sim):
    sim = make_sim(room="empty_room", seed=1, actors=False)
    sim.capture()
    renderer: StillCameraRenderer = sim._renderer
    robot = renderer._moving[0]
    robot.corners_local_m = robot.corners_local_m * 0.05  # a speck at its origin
    light = sim._lighting()
    rgba, seg = renderer.frame(light, {robot.body})
    whole_rgba, whole_seg = renderer._render(None, light)
    assert (seg == robot.body).sum() == (whole_seg == robot.body).sum() > 0
    assert _differing_fraction(rgba[:, :, :3], whole_rgba[:, :, :3]) <= MAX_DIFFERING_FRACTION


def test_the_still_room_is_rendered_once_a_lighting_step(make_sim, monkeypatch):
    sim = make_sim(room="office_1", seed=3)  # 10 fps: ten frames a 1 s lighting step
    renderer: StillCameraRenderer = sim._renderer
    whole_renders = []
    render = renderer._render

    def counting(window, light):
        if window is None:
            whole_renders.append(sim.t_s)
        return render(window, light)

    monkeypatch.setattr(renderer, "_render", counting)
    _drive([sim], 21)
    assert whole_renders == pytest.approx([0.0, 1.0, 2.0])
