"""Bad input on the command line is one line naming the option or the thing, never a
traceback: numbers out of bounds (nan, inf, zero, negative) and empty keys are refused as
the command line is parsed; ports in use and unknown hosts name host:port."""

import errno
import socket
import subprocess
import sys

import pytest
from pydantic import BaseModel, Field, ValidationError

from camservo.cli.main import one_line, run
from camservo.errors import CamservoError
from netutil import free_port

CLI = "from camservo.cli.main import main; main()"


def camservo(*args, timeout=60):
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=timeout
    )


def the_line(stderr):
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["robot-agent", "--timeout-s", "0"], "--timeout-s"),
        (["robot-agent", "--timeout-s", "-1"], "--timeout-s"),
        (["robot-agent", "--timeout-s", "nan"], "--timeout-s"),
        (["robot-agent", "--timeout-s", "11"], "--timeout-s"),
        (["robot-agent", "--key", ""], "--key"),
        (["robot-agent", "--key", "/cmd_vel"], "--key"),
        (["robot-agent", "--key", "robot/*"], "--key"),
        (["robot-agent", "--baud", "0"], "--baud"),
        (["sim", "serve", "--port", "99999"], "--port"),
        (["gui", "--port", "99999"], "--port"),
        (["sim", "serve", "--port", "0"], "--port"),
        (["sim", "serve", "--key", ""], "--key"),
        (["sim", "record", "--seconds", "nan", "--out", "{tmp}/bag"], "--seconds"),
        (["sim", "record", "--seconds", "inf", "--out", "{tmp}/bag"], "--seconds"),
        (["sim", "record", "--seconds", "-1", "--out", "{tmp}/bag"], "--seconds"),
        (["sim", "snapshot", "--seed", "-1", "--out", "{tmp}/x.png"], "--seed"),
        (["spin", "-d", "{tmp}/d", "--spin-seconds", "nan"], "--spin-seconds"),
        (["spin", "-d", "{tmp}/d", "--key", ""], "--key"),
        (["wander", "-d", "{tmp}", "--minutes", "inf"], "--minutes"),
        (["wander", "-d", "{tmp}", "--minutes", "0"], "--minutes"),
        (["follow", "-d", "{tmp}", "--max-seconds", "nan"], "--max-seconds"),
        (["follow", "-d", "{tmp}", "--seed", "-3"], "--seed"),
        (["train", "detector", "-d", "{tmp}", "--epochs", "0"], "--epochs"),
        (["train", "detector", "-d", "{tmp}", "--steps", "0"], "--steps"),
        (["train", "orientation", "-d", "{tmp}", "--name", "../../elsewhere"], "--name"),
        (["demo", "--seed", "-1", "--out", "{tmp}/demo"], "--seed"),
        (["spin", "-d", "{tmp}/d", "--tls-ca", "{tmp}/no-such.pem"], "--tls-ca"),
    ],
)
def test_values_out_of_bounds_are_one_line_before_anything_runs(tmp_path, capsys, args, option):
    code = run([a.format(tmp=tmp_path) for a in args])
    assert code == 2
    line = the_line(capsys.readouterr().err)
    assert line.startswith("error:") and f"'{option}'" in line
    assert not (tmp_path / "d").exists() and not (tmp_path / "bag").exists()


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--video", "{tmp}/v.mp4"], "--video and --boxes go together"),
        (["--images", "{tmp}", "--video", "{tmp}/v.mp4", "--boxes", "{tmp}/b"], "not both"),
        (["--images", "{tmp}", "--classes", "robot"], "want class ids like 1 or 1,3"),
        (["--images", "{tmp}/none"], "no such folder"),
        (["--spins-of", "minibot"], "want MODEL=DEPLOYMENT"),
        (["--spins-of", "mini bot={tmp}"], "is not a model name"),
        (["--spins-of", "minibot={tmp}/none"], "minibot's deployment"),
        (["--spins-of", "turtlebot2={tmp}"], "is this deployment's own model"),
    ],
)
def test_the_detector_s_own_pictures_are_refused_in_one_line(tmp_path, capsys, args, says):
    (tmp_path / "deployment.yaml").write_text("{}\n")
    code = run(["train", "detector", "-d", str(tmp_path), *(a.format(tmp=tmp_path) for a in args)])
    assert code == 2
    assert says in the_line(capsys.readouterr().err)


def test_timeout_zero_for_the_agent_is_one_line_in_its_own_process():
    out = camservo("robot-agent", "--timeout-s", "0")
    assert out.returncode == 2 and out.stdout == ""
    assert "Invalid value for '--timeout-s': must be a finite number and > 0" in the_line(
        out.stderr
    )


@pytest.mark.parametrize("command", [["spin"], ["gui", "--port", "1"]])
def test_a_deployment_folder_that_cannot_be_made_is_one_line(command):
    out = camservo(*command, "-d", "/dev/null/x")
    assert out.returncode == 2
    assert "'/dev/null/x'" in the_line(out.stderr)


def test_sim_serve_on_a_port_in_use_names_host_port_and_the_problem():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = camservo("sim", "serve", "--port", str(port), "--zenoh-listen", "tcp/127.0.0.1:0")
    assert out.returncode == 2
    line = the_line(out.stderr)
    assert f"camera stream 127.0.0.1:{port} cannot be served" in line
    assert "Address already in use" in line


def test_sim_serve_on_a_zenoh_port_in_use_names_it():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        endpoint = f"tcp/127.0.0.1:{port}"
        out = camservo("sim", "serve", "--port", str(free_port()), "--zenoh-listen", endpoint)
    assert out.returncode == 2
    line = the_line(out.stderr)
    assert endpoint in line and "Address already in use" in line
    assert ".rs:" not in line  # zenoh's Rust source locations are left out


def test_sim_serve_on_an_unknown_host_says_so():
    out = camservo("sim", "serve", "--host", "no-such-host.invalid", "--port", str(free_port()))
    assert out.returncode == 2
    assert "camera stream no-such-host.invalid:" in the_line(out.stderr)
    assert "unknown host" in out.stderr


class _Speed(BaseModel):
    v_mps: float = Field(gt=0)


def test_every_kind_of_user_error_is_one_line_and_bugs_are_not_hidden():
    with pytest.raises(ValidationError) as invalid:
        _Speed(v_mps=-1)
    assert one_line(invalid.value) == "_Speed: v_mps: Input should be greater than 0"
    assert one_line(CamservoError("a\nb")) == "a b"
    denied = OSError(errno.EACCES, "Permission denied", "/etc/camservo")
    assert one_line(denied) == "'/etc/camservo': Permission denied"
    assert one_line(OSError("no file named")) is None  # a bug: its traceback shows
    assert one_line(ValueError("x")) is None


def test_zenoh_flags_reach_the_deployment_s_robot_link(tmp_path, capsys):
    password = tmp_path / "pw"
    password.write_text("s3cret\n")
    ca = tmp_path / "ca.pem"
    ca.write_text("not read here\n")
    flags = ["--zenoh-user", "controller", "--zenoh-password-file", str(password)]
    code = run(["wander", "-d", str(tmp_path), *flags, "--tls-ca", str(ca)])
    assert code == 2  # no turn model yet: the step refuses after the flags were taken
    assert "rotation.json" in capsys.readouterr().err
    written = (tmp_path / "deployment.yaml").read_text()
    assert "user: controller" in written and f"password_file: {password}" in written
    assert f"tls_ca: {ca}" in written
    assert "s3cret" not in written  # the password itself stays in its file


def test_a_user_without_a_password_file_is_one_line(tmp_path, capsys):
    assert run(["wander", "-d", str(tmp_path), "--zenoh-user", "controller"]) == 2
    line = the_line(capsys.readouterr().err)
    assert "user and password_file go together" in line
