"""Drivers: what the robot agent does with each command. Each can be stopped and closed."""

from __future__ import annotations

import abc
import sys
from typing import TextIO

from camservo.errors import CamservoError
from camservo.types import STOP, Twist


class Driver(abc.ABC):
    @abc.abstractmethod
    def apply(self, twist: Twist) -> None:
        """Drive the motors at this command until the next one."""

    def stop(self) -> None:
        self.apply(STOP)

    def close(self) -> None:
        self.stop()


class PrintDriver(Driver):
    """Prints each command: for trying the link before wiring motors."""

    def __init__(self, out: TextIO | None = None) -> None:
        self.out = out or sys.stdout

    def apply(self, twist: Twist) -> None:
        print(
            f"v_mps={twist.v_mps:+.3f} omega_radps={twist.omega_radps:+.3f}",
            file=self.out,
            flush=True,
        )


class SerialDriver(Driver):
    """One text line per command on a serial port, for a microcontroller to parse.

    The line is `line_format` filled with v_mps and omega_radps; the default is
    "V <v_mps> W <omega_radps>\\n" with three decimals.
    """

    def __init__(
        self, port: str, baud: int = 115200, line_format: str = "V {v:.3f} W {w:.3f}\n"
    ) -> None:
        import serial

        try:
            self.serial = serial.Serial(port, baudrate=baud, timeout=0, write_timeout=0.2)
        except (serial.SerialException, OSError) as err:
            raise CamservoError(f"serial port {port!r} cannot be opened: {err}") from err
        self.line_format = line_format

    def apply(self, twist: Twist) -> None:
        self.serial.write(
            self.line_format.format(v=twist.v_mps, w=twist.omega_radps).encode("ascii")
        )

    def close(self) -> None:
        try:
            self.stop()
        finally:
            self.serial.close()
