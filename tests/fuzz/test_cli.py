"""Fuzz the command line in process (`camservo.cli.main.run`): every command, with any of
its options (read from the CLI itself, so a new option is fuzzed too) given values that
are plausible, out of bounds, or any text.

Nothing moves or trains: every function a command ends in (opening the devices, a step,
the simulator's record and serve, the demo, the robot agent, the page's server) is
replaced by one that refuses to run, and the deployment folder is one of the test's own.
So a command line either is refused in one line as it is parsed or as its config is read
(exit 2, "error: ..."), or gets as far as that function (its refusal, also one line), or
prints its help (exit 0). Never a traceback."""

from __future__ import annotations

import contextlib
import io
import json

import pytest
import typer
from hypothesis import event, given
from hypothesis import strategies as st

from camservo.cli.events import Settings
from camservo.cli.main import app, run
from camservo.errors import CamservoError
from camservo.sim.rooms import ROOMS
from fuzz.kit import SPECIAL_NUMBERS, SPECIAL_TEXT, fuzz


class WouldRunError(CamservoError):
    """What a command's last function says instead of running."""


# module attribute -> what it does; the commands import them when they run.
ENDS = {
    "camservo.deploy.devices.open_devices": "open the devices",
    "camservo.spin.steps.label_spins": "label spins",
    "camservo.detect.steps.train_detector": "train the detector",
    "camservo.orient.steps.label_orientation": "label orientation",
    "camservo.orient.steps.train_orientation_step": "train orientation",
    "camservo.sim.session.snapshot": "render a snapshot",
    "camservo.sim.session.contact_sheet": "render a contact sheet",
    "camservo.sim.session.record": "record the simulator",
    "camservo.sim.serve.serve": "serve the simulator",
    "camservo.deploy.demo.run_demo": "run the demo",
    "camservo.agent.agent.RobotAgent": "start the robot agent",
    "camservo.agent.drivers.SerialDriver": "open a serial port",
    "camservo.gui.server.run_gui": "serve the page",
    "camservo.perception.track.track": "track footage",
}


def _refuse(what: str):
    def refused(*args, **kwargs):
        raise WouldRunError(f"fuzz: would {what}")

    return refused


def _leaves(command, path=()):
    """(command path, its options) for every command that runs something."""
    subcommands = getattr(command, "commands", None)
    if subcommands is not None:
        for name, sub in sorted(subcommands.items()):
            yield from _leaves(sub, (*path, name))
    else:
        yield path, [p for p in command.params if p.opts[0].startswith("-")]


LEAVES = list(_leaves(typer.main.get_command(app)))
# The options each case sets to the test's own places (given last: the last one counts).
ANCHORED = {"--deployment", "--out"}


@pytest.fixture(scope="module")
def places(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    good, broken = root / "good", root / "broken"
    good.mkdir()
    broken.mkdir()
    (broken / "deployment.yaml").write_text("sim: [unclosed\n")
    (root / "password").write_text("secret\n")
    (root / "users").write_text("user:secret\n")
    (root / "sim.yaml").write_text("room: workshop\ncamera: {width_px: 64, height_px: 48}\n")
    (root / "drive.yaml").write_text("segments: [{seconds: 1}]\n")
    (root / "empty").write_text("")
    with pytest.MonkeyPatch.context() as mp:
        for target, what in ENDS.items():
            mp.setattr(target, _refuse(what))
        yield root


def values(option: str, root):
    """A value for an option: one it might well take, a number, a path, any text."""
    likely = {
        "--room": sorted(ROOMS),
        "--robot": ["turtlebot2", "husky", str(root / "x.urdf")],
        "--devices": ["sim", "sim_service", "real"],
        "--camera": ["0", "rtsp://127.0.0.1:1/x", str(root / "none.mp4")],
        "--key": ["cmd_vel", "robot1/cmd_vel", "a/**", "/cmd_vel", "a//b"],
        "--zenoh-connect": ["tcp/127.0.0.1:7447", "tcp/[::1]:1", "udp/x:y", "nonsense"],
        "--zenoh-listen": ["tcp/127.0.0.1:0", "tcp/0.0.0.0:7447", "tls/127.0.0.1:1"],
        "--listen": ["tcp/127.0.0.1:0", "tcp/0.0.0.0:7447", "unixsock-stream//tmp/x"],
        "--connect": ["tcp/127.0.0.1:7447", "quic/[::]:1"],
        "--method": ["linear", "motion"],
        "--profile": ["default", "small"],
        "--driver": ["print", "serial"],
        "--msg-type": ["Twist", "TwistStamped"],
        "--wire": ["bridge", "rmw_zenoh"],
        "--ros-domain-id": ["0", "232", "233", "-1"],
        "--drive": ["straight", "spin", "square", "random", str(root / "drive.yaml")],
        "--model": ["yolov8n.yaml", "x.pt"],
        "--host": ["127.0.0.1", "0.0.0.0", "::1", "no.such.host"],
        "--events": ["rich", "json"],
        "--name": ["model", "..", "a/b", ""],
        "--zenoh-user": ["user", ""],
    }.get(option, [])
    paths = [root / n for n in ("sim.yaml", "password", "users", "empty", "none", "good")]
    return st.one_of(
        st.sampled_from(likely or ["x"]),
        st.sampled_from([str(x) for x in SPECIAL_NUMBERS]),
        st.integers(-(2**70), 2**70).map(str),
        st.floats().map(repr),
        st.sampled_from([str(p) for p in paths]),
        st.sampled_from([t for t in SPECIAL_TEXT if "\x00" not in t]),
        st.text(st.characters(exclude_characters="\x00"), max_size=20),
    )


@st.composite
def command_lines(draw, root):
    path, options = draw(st.sampled_from(LEAVES))
    args = []
    if draw(st.integers(0, 5)) == 0:
        args += ["--events", draw(values("--events", root))]
    args += draw(st.lists(st.sampled_from(["--json", "-q", "-v"]), max_size=2, unique=True))
    args += list(path)
    free = [o for o in options if o.opts[0] not in ANCHORED]
    for option in draw(st.lists(st.sampled_from(free), max_size=6)) if free else []:
        if option.is_flag:
            args.append(draw(st.sampled_from(option.opts + option.secondary_opts)))
        else:
            args += [option.opts[0], draw(values(option.opts[0], root))]
    names = {o.opts[0] for o in options}
    if "--deployment" in names:
        args += [
            "--deployment",
            str(root / draw(st.sampled_from(["good", "good", "good", "broken"]))),
        ]
    if "--out" in names:
        args += ["--out", str(root / "out")]
    if draw(st.integers(0, 15)) == 0:
        args.append("--help")
    return args


@pytest.mark.slow  # about 4 s: make test runs it, make test-fast does not
@fuzz(200)
@given(data=st.data())
def test_a_command_line_is_help_or_one_line_never_a_traceback(places, data):
    args = data.draw(command_lines(places), label="argv")
    (places / "good" / "deployment.yaml").write_text("")  # commands write it back
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = run(args)
        json_on = Settings.json  # --json parsed: the rich lines went to stderr
    finally:
        Settings.events, Settings.json = "rich", False
    said = out.getvalue() + err.getvalue()
    assert "Traceback" not in said, said
    assert code in (0, 2), (code, said)  # 1 is an internal error: camservo's bug
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    if json_on:
        if code == 2:  # its summary ends stdout
            summary = json.loads(out.getvalue().splitlines()[-1])
            assert summary["exit_code"] == 2 and summary["error"], summary
        return
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("error: "), err.getvalue()
        event("ran to its end" if "fuzz: would" in lines[0] else "refused")
    if code == 0:
        assert not lines, err.getvalue()
        event("help")
