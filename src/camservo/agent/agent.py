"""`camservo robot-agent`: runs on the robot's computer, takes cmd_vel from Zenoh.

It takes TwistStamped (or Twist) as the bridge wire carries it (the plain payload on
`cmd_vel`) or as rmw_zenoh's publishers send it (its key, a sample only with a well-formed
attachment; the agent's node `camservo_agent` and its subscription are in the ROS 2
graph by their liveliness tokens). Each valid command goes to the driver. A payload that
is not the configured message is counted and dropped; nothing a peer sends can crash the
agent. No valid command for
timeout_s (the controller gone, the network down) stops the robot, and the agent stops
it again on exit.

Whoever can reach the agent's listener can drive the robot, so the agent refuses to
listen beyond loopback unless peers must authenticate (a user/password dictionary, or
mutual TLS on tls/ endpoints), or it is told `insecure`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import zenoh
from pydantic import Field

from camservo.agent.drivers import Driver
from camservo.errors import CamservoError
from camservo.io.base import ClosedOnExit
from camservo.io.zenoh_link import (
    CmdVelWire,
    CommandSubscription,
    ZenohConfig,
    open_session,
    sample_twist,
    unguarded_listeners,
)
from camservo.types import Twist

AGENT_NODE_NAME = "camservo_agent"


class AgentConfig(CmdVelWire):
    zenoh: ZenohConfig = ZenohConfig(listen=["tcp/127.0.0.1:7447"])
    timeout_s: float = Field(0.5, gt=0, le=10)
    max_v_mps: float = Field(0.7, gt=0)
    max_omega_radps: float = Field(3.0, gt=0)
    insecure: bool = Field(False, description="listen beyond loopback with no authentication")


def check_guarded(cfg: AgentConfig) -> None:
    """Refuse, in one line, listeners that would let anyone on the network drive."""
    open_to_all = unguarded_listeners(cfg.zenoh)
    if open_to_all and not cfg.insecure:
        raise CamservoError(
            f"robot agent: listening on {', '.join(open_to_all)} with no authentication "
            "lets anyone on that network drive the robot; require a user and password "
            "(--zenoh-users-file) or mutual TLS on tls/ endpoints (--tls-ca, --tls-cert, "
            "--tls-key), or listen on loopback, or pass --insecure on a network you trust"
        )


@dataclass
class AgentStats:
    received: int = 0
    malformed: int = 0
    timeouts: int = 0
    last: Twist = field(default_factory=Twist)


class RobotAgent(ClosedOnExit):
    """Subscribed from construction on; `close` (or leaving `with`) stops the robot."""

    def __init__(
        self, cfg: AgentConfig, driver: Driver, session: zenoh.Session | None = None
    ) -> None:
        if session is None:
            check_guarded(cfg)
        self.cfg, self.driver = cfg, driver
        self.stats = AgentStats()
        self._lock = threading.Lock()
        self._last_valid_s: float | None = None
        self._stopped = True
        self._own_session = session is None
        self.session = open_session(cfg.zenoh) if session is None else session
        self._done = threading.Event()
        try:
            self.subscription = CommandSubscription(
                self.session, cfg, AGENT_NODE_NAME, self._on_sample
            )
        except BaseException:
            if self._own_session:
                self.session.close()
            raise
        self._watchdog = threading.Thread(target=self._watch, name="agent-watchdog", daemon=True)
        self._watchdog.start()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            twist = sample_twist(sample, self.cfg)
        except CamservoError:
            with self._lock:
                self.stats.malformed += 1
            return
        twist = twist.clipped(self.cfg.max_v_mps, self.cfg.max_omega_radps)
        with self._lock:
            if self._done.is_set():
                return
            self.driver.apply(twist)
            self.stats.received += 1
            self.stats.last = twist
            self._last_valid_s, self._stopped = time.monotonic(), twist.is_zero

    def _watch(self) -> None:
        while not self._done.wait(self.cfg.timeout_s / 5):
            with self._lock:
                silent = (
                    self._last_valid_s is None
                    or time.monotonic() - self._last_valid_s > self.cfg.timeout_s
                )
                if silent and not self._stopped:
                    self.driver.stop()
                    self.stats.timeouts += 1
                    self.stats.last = Twist()
                    self._stopped = True

    def close(self) -> None:
        if self._done.is_set():
            return
        self._done.set()
        self._watchdog.join(timeout=2.0)
        with self._lock:
            self.subscription.undeclare()
            self.driver.close()
        if self._own_session:
            self.session.close()

    def run_forever(self) -> None:
        """Block until Ctrl-C, SIGTERM or SIGHUP; the robot is stopped on the way out."""
        from camservo.interrupt import stop_on_signals

        try:
            with stop_on_signals() as stop:
                while not stop.requested:
                    time.sleep(0.1)
        finally:
            self.close()
