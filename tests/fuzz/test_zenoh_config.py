"""Fuzz the Zenoh settings a person gives (`--zenoh-config FILE`, endpoints, the user
and password files, TLS files) as the links and the robot agent turn them into a Zenoh
config and check its listeners, without opening a session.

Each is refused in one line (CamservoError, or the settings' ValidationError), or gives
a config; and a listener on the network with no authentication is always named."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from camservo.io.zenoh_link import ZenohConfig, unguarded_listeners, zenoh_config
from fuzz.kit import damaged_bytes, fuzz, json_values, mutated, refused_or_done, validated

OPEN = ["tcp/0.0.0.0:7447", "udp/192.168.1.20:7447", "tcp/[::]:7447", "tcp/robot.lan:7447"]
LOOPBACK = ["tcp/127.0.0.1:0", "tcp/[::1]:7447", "tcp/localhost:7447", "unixsock-stream//tmp/z"]
ODD = ["", "tcp/", "nonsense", "tcp/127.0.0.1:99999", "tls/127.0.0.1:1#iface=lo", "x" * 300]
FILE = {
    "mode": "peer",
    "listen": {"endpoints": ["tcp/0.0.0.0:7447"]},
    "connect": {"endpoints": []},
    "scouting": {"multicast": {"enabled": False}},
    "transport": {"auth": {"usrpwd": {"user": "robot", "password": "secret"}}},
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("zenoh")
    return root


def endpoints():
    return st.lists(
        st.sampled_from(OPEN + LOOPBACK + ODD) | st.text(max_size=20), min_size=0, max_size=3
    )


@fuzz(150)
@given(
    listen=st.none() | endpoints(),
    connect=st.none() | endpoints(),
    config_text=st.none()
    | mutated(FILE, max_changes=2).map(json.dumps)
    | damaged_bytes(json.dumps(FILE).encode()).map(lambda b: b.decode("latin-1"))
    | json_values.map(json.dumps),
    password=st.none() | st.sampled_from([b"secret\n", b"", b"\n", b"\xff\xfe", b"a\x00b"]),
    users=st.none() | st.sampled_from([b"robot:secret\n", b"", b"no colon", b"\xff:\xfe"]),
    mode=st.none() | st.sampled_from(["peer", "client"]),
)
def test_zenoh_settings_are_refused_in_one_line_or_their_open_listeners_are_named(
    files, listen, connect, config_text, password, users, mode
):
    settings: dict = {"listen": listen, "connect": connect, "mode": mode}
    if config_text is not None:
        (files / "zenoh.json5").write_text(config_text)
        settings["config_file"] = files / "zenoh.json5"
    if password is not None:
        (files / "password").write_bytes(password)
        settings |= {"user": "robot", "password_file": files / "password"}
    if users is not None:
        (files / "users").write_bytes(users)
        settings["users_file"] = files / "users"
    cfg = validated(ZenohConfig, settings)
    if cfg is None:
        return
    refused_or_done(zenoh_config, cfg)
    named = refused_or_done(unguarded_listeners, cfg)
    if named is None or config_text is not None or users is not None:
        return
    for endpoint in listen or []:
        if endpoint in OPEN:
            assert endpoint in named, (endpoint, named)
        if endpoint in LOOPBACK:
            assert endpoint not in named, (endpoint, named)
