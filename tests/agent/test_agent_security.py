"""Who can drive the robot: the agent refuses listeners open to the network unless peers
must authenticate (user/password or mutual TLS), and those really keep others out."""

import json
import shutil
import subprocess
import sys
import time

import pytest

from camservo.agent.agent import AgentConfig, RobotAgent, check_guarded
from camservo.agent.drivers import Driver
from camservo.errors import CamservoError
from camservo.io.zenoh_link import (
    ZenohConfig,
    ZenohLinkConfig,
    ZenohRobotLink,
    is_loopback,
    unguarded_listeners,
    zenoh_config,
)
from camservo.types import Twist
from netutil import free_port

CLI = "from camservo.cli.main import main; main()"


class Recorded(Driver):
    def __init__(self):
        self.applied = []

    def apply(self, twist):
        self.applied.append(twist)


@pytest.mark.parametrize(
    ("endpoint", "loopback"),
    [
        ("tcp/127.0.0.1:7447", True),
        ("tcp/127.8.0.1:7447", True),
        ("tcp/[::1]:7447", True),
        ("tcp/localhost:7447", True),
        ("udp/127.0.0.1:7447#iface=lo", True),
        ("unixsock-stream//tmp/camservo.sock", True),
        ("tcp/0.0.0.0:7447", False),
        ("tcp/[::]:7447", False),
        ("tcp/192.168.1.20:7447", False),
        ("tls/robot.local:7447", False),
        ("tcp/127.0.0.1.example.com:7447", False),
    ],
)
def test_loopback_endpoints_are_told_from_network_ones(endpoint, loopback):
    assert is_loopback(endpoint) is loopback


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """A CA and two leaf certificates for localhost (openssl, about 50 ms)."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    d = tmp_path_factory.mktemp("pki")

    def ssl(*args):
        subprocess.run(["openssl", *args], cwd=d, check=True, capture_output=True)

    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    ssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=ca")
    (d / "san.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    for name in ("robot", "controller"):
        ssl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", "/CN=localhost")
        ssl(
            "x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", "san.cnf",
        )  # fmt: skip
    return d


@pytest.fixture
def users(tmp_path):
    (tmp_path / "users.txt").write_text("controller:s3cret\n")
    (tmp_path / "right.pw").write_text("s3cret\n")
    (tmp_path / "wrong.pw").write_text("guess\n")
    return tmp_path


def test_the_agent_refuses_to_listen_on_the_network_without_authentication(pki, users):
    for listen in (["tcp/0.0.0.0:7447"], ["tcp/127.0.0.1:7447", "tcp/[::]:7447"]):
        with pytest.raises(CamservoError, match="anyone on that network drive the robot"):
            RobotAgent(AgentConfig(zenoh=ZenohConfig(listen=listen)), Recorded())
    # Server-only TLS encrypts, but any peer may still connect and drive.
    tls_only = ZenohConfig(
        listen=["tls/0.0.0.0:7447"], tls_cert=pki / "robot.pem", tls_key=pki / "robot.key"
    )
    with pytest.raises(CamservoError, match=r"tls/0\.0\.0\.0:7447"):
        check_guarded(AgentConfig(zenoh=tls_only))
    # Mutual TLS covers tls/ endpoints only: a plain tcp/ one beside it stays open.
    mutual = {"tls_ca": pki / "ca.pem", "tls_cert": pki / "robot.pem", "tls_key": pki / "robot.key"}
    both = ZenohConfig(listen=["tls/0.0.0.0:7447", "tcp/0.0.0.0:7448"], **mutual)
    assert unguarded_listeners(both) == ["tcp/0.0.0.0:7448"]
    check_guarded(AgentConfig(zenoh=ZenohConfig(listen=["tls/0.0.0.0:7447"], **mutual)))
    check_guarded(
        AgentConfig(zenoh=ZenohConfig(listen=["tcp/0.0.0.0:7447"], users_file=users / "users.txt"))
    )
    check_guarded(AgentConfig(zenoh=ZenohConfig(listen=["tcp/0.0.0.0:7447"]), insecure=True))


def test_a_zenoh_config_file_is_judged_by_what_zenoh_would_listen_on(tmp_path, users):
    bare = tmp_path / "bare.json5"
    bare.write_text("{}")  # zenoh's own default: a peer listens on tcp/[::]:0
    assert unguarded_listeners(ZenohConfig(config_file=bare)) == ["tcp/[::]:0"]
    guarded = tmp_path / "guarded.json5"
    auth = {"usrpwd": {"dictionary_file": str(users / "users.txt")}}
    guarded.write_text(
        json.dumps({"listen": {"endpoints": ["tcp/0.0.0.0:7447"]}, "transport": {"auth": auth}})
    )
    assert unguarded_listeners(ZenohConfig(config_file=guarded)) == []
    # Settings given beside the file go on top of it.
    on_top = ZenohConfig(config_file=bare, listen=["tcp/127.0.0.1:7447"])
    assert unguarded_listeners(on_top) == []


def test_robot_agent_command_refuses_an_open_listener_in_one_line():
    out = subprocess.run(
        [sys.executable, "-c", CLI, "robot-agent", "--listen", "tcp/0.0.0.0:7447"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and out.stdout == ""  # no driver was opened
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    assert "tcp/0.0.0.0:7447" in lines[0] and "--insecure" in lines[0]


def drive_and_count(agent_zenoh, controller_zenoh):
    """Commands the agent's driver got from a controller during about a second."""
    driver = Recorded()
    with (
        RobotAgent(AgentConfig(zenoh=agent_zenoh), driver),
        ZenohRobotLink(ZenohLinkConfig(zenoh=controller_zenoh)) as link,
    ):
        time.sleep(0.4)  # the session's handshake
        for _ in range(5):
            link.send(Twist(0.2, 0.0))
            time.sleep(0.05)
        time.sleep(0.15)
    return sum(1 for twist in driver.applied if twist == Twist(0.2, 0.0))


def test_user_and_password_let_the_controller_in_and_keep_a_wrong_one_out(users):
    port = free_port()
    agent = ZenohConfig(listen=[f"tcp/127.0.0.1:{port}"], users_file=users / "users.txt")

    def controller(password):
        return ZenohConfig(
            connect=[f"tcp/127.0.0.1:{port}"], listen=[], user="controller", password_file=password
        )

    assert drive_and_count(agent, controller(users / "right.pw")) >= 5
    assert drive_and_count(agent, controller(users / "wrong.pw")) == 0
    assert drive_and_count(agent, ZenohConfig(connect=[f"tcp/127.0.0.1:{port}"], listen=[])) == 0


def test_mutual_tls_lets_a_certified_controller_in_and_keeps_others_out(pki):
    port = free_port()
    agent = ZenohConfig(
        listen=[f"tls/localhost:{port}"],
        tls_ca=pki / "ca.pem",
        tls_cert=pki / "robot.pem",
        tls_key=pki / "robot.key",
    )
    to_agent = {"connect": [f"tls/localhost:{port}"], "listen": []}
    certified = ZenohConfig(
        **to_agent,
        tls_ca=pki / "ca.pem",
        tls_cert=pki / "controller.pem",
        tls_key=pki / "controller.key",
    )
    assert drive_and_count(agent, certified) >= 5
    assert drive_and_count(agent, ZenohConfig(**to_agent, tls_ca=pki / "ca.pem")) == 0


def test_the_zenoh_config_carries_the_keys_of_zenoh_1_10(pki, users):
    cfg = ZenohConfig(
        user="controller",
        password_file=users / "right.pw",
        users_file=users / "users.txt",
        tls_ca=pki / "ca.pem",
        tls_cert=pki / "controller.pem",
        tls_key=pki / "controller.key",
    )
    effective = json.loads(str(zenoh_config(cfg)))
    usrpwd = effective["transport"]["auth"]["usrpwd"]
    assert usrpwd == {
        "user": "controller",
        "password": "s3cret",  # read from the file, without its newline
        "dictionary_file": str(users / "users.txt"),
    }
    tls = effective["transport"]["link"]["tls"]
    assert tls["root_ca_certificate"] == str(pki / "ca.pem")
    assert tls["listen_certificate"] == tls["connect_certificate"] == str(pki / "controller.pem")
    assert tls["listen_private_key"] == tls["connect_private_key"] == str(pki / "controller.key")
    assert tls["enable_mtls"] is True


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"user": "controller"}, "user and password_file go together"),
        ({"tls_cert": "a.pem"}, "tls_cert and tls_key go together"),
    ],
)
def test_half_given_credentials_are_refused(fields, message):
    with pytest.raises(ValueError, match=message):
        ZenohConfig(**fields)


def test_missing_or_empty_credential_files_are_one_line(tmp_path):
    (tmp_path / "empty.pw").write_text("\n")
    with pytest.raises(CamservoError, match=r"password file .*empty\.pw' is empty"):
        zenoh_config(ZenohConfig(user="u", password_file=tmp_path / "empty.pw"))
    with pytest.raises(CamservoError, match=r"users file .*nope\.txt' does not exist"):
        zenoh_config(ZenohConfig(users_file=tmp_path / "nope.txt"))


def test_robot_agent_command_takes_a_users_file_and_drives_for_the_right_password(users):
    import signal
    import threading

    port = free_port()
    args = ["robot-agent", "--listen", f"tcp/127.0.0.1:{port}"]
    proc = subprocess.Popen(
        [sys.executable, "-c", CLI, *args, "--zenoh-users-file", str(users / "users.txt")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        for password, speed in (("wrong.pw", 0.1), ("right.pw", 0.2)):
            controller = ZenohConfig(
                connect=[f"tcp/127.0.0.1:{port}"],
                listen=[],
                user="controller",
                password_file=users / password,
            )
            with ZenohRobotLink(ZenohLinkConfig(zenoh=controller)) as link:
                time.sleep(0.5)
                link.send(Twist(speed, 0.0))
                time.sleep(0.3)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
        reader.join(timeout=5)
    assert proc.returncode == 0, proc.stderr.read()
    assert any(line.startswith("v_mps=+0.200") for line in lines)
    assert not any(line.startswith("v_mps=+0.100") for line in lines)
