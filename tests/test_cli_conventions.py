"""The command line's conventions, run in this process: --version, -h, the robot message
flags on every command that moves a robot, the logging options, --json, and the exit codes
(0 ok, 2 the user's error, 3 a safety stop, 1 camservo's own bug, 130 interrupted)."""

import json
import logging
from importlib.metadata import version
from typing import get_args

import pytest
import typer

from camservo.cli import events, outcome
from camservo.cli.events import RichEvents, Settings, make_sink
from camservo.cli.main import app, run
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.run import FollowSummary, run_follow
from camservo.events import Message, Progress
from control.fakes import TopDownWorld, WorldCamera, WorldPerception, WorldRobot

MOVING = [["spin"], ["wander"], ["follow"], ["gui"], ["robot-agent"], ["sim", "serve"]]


def lines(text):
    return [line for line in text.splitlines() if line.strip()]


@pytest.fixture(autouse=True)
def _fresh_settings():
    yield
    Settings.events, Settings.json, Settings.quiet, Settings.verbose = "rich", False, False, False
    logging.getLogger("camservo").setLevel(logging.NOTSET)


def test_version_is_the_package_s(capsys):
    assert run(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"camservo {version('camservo')}"


def _paths(command, path=()):
    """Every command and group, as the words that name it."""
    yield path
    for name, sub in sorted(getattr(command, "commands", {}).items()):
        yield from _paths(sub, (*path, name))


@pytest.mark.parametrize("path", list(_paths(typer.main.get_command(app))), ids=" ".join)
def test_minus_h_is_help_on_every_command_and_group(capsys, path):
    assert run([*path, "-h"]) == 0
    out = capsys.readouterr().out
    assert "Usage:" in out and "--help" in out and "-h" in out


@pytest.mark.parametrize("path", MOVING, ids=" ".join)
def test_every_moving_command_takes_the_message_flags_and_a_zenoh_config(capsys, path):
    assert run([*path, "-h"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for flag in ("--msg-type", "--wire", "--ros-domain-id", "--zenoh-config"):
        assert flag in out, flag
    assert "TwistStamped" in out and "rmw_zenoh" in out


def test_the_message_choices_are_the_library_s():
    from camservo.cli import params
    from camservo.io.devices import DeviceKind
    from camservo.io.ros2 import TwistType, Wire

    assert set(get_args(params.TwistTypeName)) == set(get_args(TwistType))
    assert set(get_args(params.WireName)) == set(get_args(Wire))
    assert set(get_args(params.DeviceKindName)) == set(get_args(DeviceKind))


@pytest.mark.parametrize(
    "args",
    [
        ["follow", "-d", "{tmp}", "--ros-domain-id", "233"],
        ["spin", "-d", "{tmp}/d", "--wire", "dds"],
        ["robot-agent", "--msg-type", "Pose"],
        ["sim", "serve", "--ros-domain-id", "-1"],
        ["follow", "--no-such-option"],
        ["--verbose", "--quiet", "sim", "rooms"],
    ],
)
def test_a_bad_option_is_exit_2_and_one_line(tmp_path, capsys, args):
    assert run([a.format(tmp=tmp_path) for a in args]) == 2
    (line,) = lines(capsys.readouterr().err)
    assert line.startswith("error: ")


def test_a_user_error_is_exit_2_and_one_line(tmp_path, capsys):
    assert run(["label", "spins", "-d", str(tmp_path / "nowhere")]) == 2
    (line,) = lines(capsys.readouterr().err)
    assert line.startswith("error: ") and "does not exist" in line


@pytest.fixture
def follow_with(monkeypatch, tmp_path):
    """`camservo follow` on stand-in devices, its step replaced by the function given."""
    import camservo.control.step
    import camservo.deploy.devices
    from camservo.io.devices import Devices

    class Opened(Devices):
        def close(self):
            pass

    monkeypatch.setattr(
        camservo.deploy.devices, "open_devices", lambda cfg, *a, **k: Opened(None, None, None)
    )

    def use(step):
        monkeypatch.setattr(camservo.control.step, "follow", step)
        return ["follow", "-d", str(tmp_path)]

    return use


def _off_the_corridor(deploy, devices, options, events, **extra):
    """The library's follow loop on a top-down world, the robot far off the path: the
    corridor's safety stop latches at once."""
    from camservo.control.step import Result, _figures, describe

    world = TopDownWorld(u=50, v=320)
    path = ImagePath(image_wh=(400, 400), corners_px=[(50, 200), (300, 200), (300, 60)])
    follower = PathFollower(path, FollowerConfig(heading_filter={"enabled": False}), 30.0)
    summary = run_follow(
        WorldCamera(world), WorldRobot(world), WorldPerception(world), follower, SafetyConfig()
    )
    events(Result("follow", _figures(summary), describe(summary)))
    return summary


def test_a_safety_stop_is_exit_3(follow_with, capsys):
    assert run(follow_with(_off_the_corridor)) == 3
    assert "left the corridor" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("summary", "code"),
    [
        (FollowSummary(completed=True), 0),
        (FollowSummary(interrupted=True), 0),
        (FollowSummary(interrupted=True, fault="robot link failed: gone"), 0),
        (FollowSummary(fault="left the corridor"), 3),
        (FollowSummary(fault="gave up after 10 s stopped without recovering: stale frame"), 3),
        (FollowSummary(fault="robot link failed: closed"), 3),
        (FollowSummary(fault="did not reach the last corner in 600 s"), 3),
    ],
)
def test_which_follow_ends_are_a_safety_stop(summary, code):
    assert outcome.follow_exit_code(summary) == code


def test_json_prints_one_summary_object_and_the_rest_goes_to_stderr(follow_with, capsys):
    assert run(["--json", *follow_with(_off_the_corridor)]) == 3
    out, err = capsys.readouterr()
    (line,) = lines(out)
    summary = json.loads(line)
    assert summary["exit_code"] == 3 and summary["outcome"] == "safety stop"
    assert summary["argv"][:2] == ["--json", "follow"] and summary["error"] is None
    assert summary["step"] == "follow" and "left the corridor" in summary["figures"]["fault"]
    assert summary["results"][0]["figures"]["completed"] is False
    assert "left the corridor" in err  # the rich line, off stdout


def test_json_with_json_events_ends_with_the_summary(follow_with, capsys):
    assert run(["--events", "json", "--json", *follow_with(_off_the_corridor)]) == 3
    parsed = [json.loads(line) for line in lines(capsys.readouterr().out)]
    assert parsed[0]["event"] == "result" and parsed[-1]["exit_code"] == 3


def test_json_summarises_a_user_error_too(tmp_path, capsys):
    assert run(["--json", "label", "spins", "-d", str(tmp_path / "nowhere")]) == 2
    summary = json.loads(capsys.readouterr().out)
    assert summary["outcome"] == "error" and "does not exist" in summary["error"]


def _broken(*args, **kwargs):
    raise ZeroDivisionError("a bug of camservo's")


def test_an_internal_error_is_exit_1_one_line_and_its_traceback_in_a_file(
    follow_with, capsys, tmp_path, monkeypatch
):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    assert run(follow_with(_broken)) == 1
    (line,) = lines(capsys.readouterr().err)
    assert line.startswith("internal error: ZeroDivisionError: a bug of camservo's")
    (saved,) = tmp_path.glob("camservo-internal-error-*.txt")
    assert str(saved) in line
    assert "Traceback" in saved.read_text() and "_broken" in saved.read_text()


def test_verbose_prints_an_internal_error_s_traceback(follow_with, capsys):
    assert run(["-v", *follow_with(_broken)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "internal error: ZeroDivisionError" in lines(err)[-1]


def test_an_interrupt_outside_a_step_loop_is_130(follow_with):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    assert run(follow_with(interrupted)) == 130


@pytest.mark.parametrize(
    ("flags", "level"), [([], logging.INFO), (["-v"], logging.DEBUG), (["-q"], logging.WARNING)]
)
def test_verbose_and_quiet_set_camservo_s_log_level_before_the_command(
    follow_with, capsys, flags, level
):
    seen = []

    def step(*args, **kwargs):
        seen.append(logging.getLogger("camservo.control").getEffectiveLevel())
        logging.getLogger("camservo.control").info("an info record")
        return FollowSummary(completed=True)

    assert run([*flags, *follow_with(step)]) == 0
    assert seen == [level]
    assert ("an info record" in capsys.readouterr().err) == (level <= logging.INFO)


def test_quiet_hides_the_progress_bars_not_the_messages(capsys):
    Settings.quiet = True
    sink = make_sink()
    sink(Progress("spin", "frames", 1, 10))
    sink(Message("spin", "place 1/3: put the robot where the camera sees it"))
    shown = events._made[-1]
    assert isinstance(shown, RichEvents) and shown.bars is None
    assert "place 1/3" in capsys.readouterr().out


def test_the_message_flags_are_written_to_the_deployment_s_robot_block(tmp_path, capsys):
    flags = ["--msg-type", "Twist", "--wire", "rmw_zenoh", "--ros-domain-id", "7"]
    assert run(["wander", "-d", str(tmp_path), *flags]) == 2  # no turn model yet
    assert "rotation.json" in capsys.readouterr().err
    from camservo.deployment import Deployment

    robot = Deployment(tmp_path).load_config().devices.robot
    assert (robot.msg_type, robot.wire, robot.ros_domain_id) == ("Twist", "rmw_zenoh", 7)
    assert run(["wander", "-d", str(tmp_path)]) == 2  # no flags: the block's stay
    robot = Deployment(tmp_path).load_config().devices.robot
    assert (robot.msg_type, robot.wire, robot.ros_domain_id) == ("Twist", "rmw_zenoh", 7)


def test_the_page_opens_the_devices_with_the_message_flags(tmp_path, monkeypatch):
    from camservo.deployment import Deployment

    seen = []

    def run_gui(deployment, *args):
        seen.append(Deployment(deployment).load_config().devices.robot)

    monkeypatch.setattr("camservo.gui.server.run_gui", run_gui)
    assert run(["gui", "-d", str(tmp_path), "--msg-type", "Twist", "--ros-domain-id", "9"]) == 0
    assert (seen[0].msg_type, seen[0].ros_domain_id) == ("Twist", 9)


@pytest.mark.parametrize(
    ("command", "target"),
    [
        (["robot-agent"], "camservo.agent.agent.RobotAgent"),
        (["sim", "serve"], "camservo.sim.serve.serve"),
    ],
)
def test_the_robot_s_stand_ins_take_the_message_flags(monkeypatch, command, target):
    configs = []

    def stand_in(*args, **kwargs):
        configs.extend(a for a in args if hasattr(a, "wire"))
        raise typer.Exit(0)

    monkeypatch.setattr(target, stand_in)
    flags = ["--msg-type", "Twist", "--wire", "rmw_zenoh", "--ros-domain-id", "4"]
    assert run([*command, *flags]) == 0
    (cfg,) = configs
    assert (cfg.msg_type, cfg.wire, cfg.ros_domain_id) == ("Twist", "rmw_zenoh", 4)
    configs.clear()
    assert run(command) == 0
    assert (configs[0].msg_type, configs[0].wire) == ("TwistStamped", "bridge")  # the defaults
