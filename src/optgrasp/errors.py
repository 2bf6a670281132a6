"""The one exception hierarchy of optgrasp.

Bad input raises a subclass of :class:`InvalidInput` whose message names the
bad value. Expected outcomes of a search (IK did not converge, a target out of
reach) are *not* exceptions: they are reported in result objects with a status.
"""

from __future__ import annotations


class OptgraspError(Exception):
    """Base class of every error raised by optgrasp."""


class InvalidInput(OptgraspError, ValueError):
    """An argument has the wrong shape, type or value; the message names it."""


class UnknownFrame(InvalidInput, KeyError):
    """A frame or link name that the robot model does not have."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


class ModelError(InvalidInput):
    """A robot description that cannot be loaded (missing or malformed URDF)."""


class NoTableFound(OptgraspError):
    """Perception found no plane that satisfies the table prior."""


class BusError(OptgraspError):
    """Communication with the servo bus failed."""


class BusTimeout(BusError):
    """No complete, valid status packet arrived in time from servo ``servo_id``."""

    def __init__(self, servo_id: int, timeout_s: float, detail: str = "") -> None:
        self.servo_id = servo_id
        self.timeout_s = timeout_s
        msg = f"no status packet from servo ID {servo_id} within {timeout_s * 1e3:.2f} ms"
        super().__init__(f"{msg}: {detail}" if detail else msg)


#: Protocol 1.0 status error bits, bit number -> readable name.
SERVO_ERROR_BITS: dict[int, str] = {
    0: "input voltage",
    1: "angle limit",
    2: "overheating",
    3: "range",
    4: "checksum",
    5: "overload",
    6: "instruction",
}


def servo_error_names(flags: int) -> list[str]:
    """Names of the error bits set in a status packet's error byte."""
    return [name for bit, name in SERVO_ERROR_BITS.items() if flags & (1 << bit)]


class ServoError(BusError):
    """Servo ``servo_id`` reported the error bits ``flags`` in its status packet."""

    def __init__(self, servo_id: int, flags: int) -> None:
        self.servo_id = servo_id
        self.flags = flags
        self.names = servo_error_names(flags)
        names = ", ".join(self.names) or "unknown"
        super().__init__(f"servo ID {servo_id} reported error 0x{flags:02X} ({names})")
