"""Dynamixel Protocol 1.0 packets: encoding and stream decoding.

Instruction packet ``FF FF ID LEN INST P1..PN CKSUM`` and status packet
``FF FF ID LEN ERR P1..PN CKSUM`` share the same framing, with
``LEN = N + 2`` and ``CKSUM = ~(ID + LEN + INST/ERR + sum(P)) & 0xFF``.
:class:`PacketDecoder` turns an arbitrary byte stream into frames, skipping
garbage and frames with a bad checksum.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from optgrasp.errors import InvalidInput

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
MAX_ID = 0xFD

PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
RESET = 0x06
SYNC_WRITE = 0x83
BULK_READ = 0x92

INSTRUCTION_NAMES: dict[int, str] = {
    PING: "PING",
    READ: "READ",
    WRITE: "WRITE",
    REG_WRITE: "REG_WRITE",
    ACTION: "ACTION",
    RESET: "RESET",
    SYNC_WRITE: "SYNC_WRITE",
    BULK_READ: "BULK_READ",
}

#: Largest parameter count a frame can carry (LEN is one byte, LEN = N + 2).
MAX_PARAMS = 253


@dataclass(frozen=True)
class Packet:
    """One decoded frame: ``code`` is the instruction (instruction packets) or
    the error byte (status packets); ``params`` the parameter bytes."""

    id: int
    code: int
    params: bytes

    @property
    def error(self) -> int:
        """The error byte, for a status packet."""
        return self.code

    def encode(self) -> bytes:
        """The frame's bytes, header and checksum included."""
        return frame(self.id, self.code, self.params)


def checksum(body: Iterable[int]) -> int:
    """Protocol 1.0 checksum of ``ID, LEN, INST/ERR, P1..PN``."""
    return (~sum(body)) & 0xFF


def _check_byte(name: str, value: int, hi: int = 0xFF) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= hi:
        raise InvalidInput(f"{name} must be an integer in [0, {hi}], got {value!r}")


def _check_id(servo_id: int, *, broadcast: bool = True) -> None:
    hi = BROADCAST_ID if broadcast else MAX_ID
    _check_byte("servo id", servo_id, hi)


def frame(servo_id: int, code: int, params: bytes | Sequence[int] = b"") -> bytes:
    """Frame ``params`` with header, ID, length, code and checksum."""
    _check_id(servo_id)
    _check_byte("instruction/error byte", code)
    try:
        params = bytes(params)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"packet parameters must be bytes 0..255, got {params!r}") from exc
    if len(params) > MAX_PARAMS:
        raise InvalidInput(f"a packet carries at most {MAX_PARAMS} parameters, got {len(params)}")
    body = bytes((servo_id, len(params) + 2, code)) + params
    return HEADER + body + bytes((checksum(body),))


def ping(servo_id: int) -> bytes:
    """PING instruction."""
    return frame(servo_id, PING)


def read(servo_id: int, address: int, length: int) -> bytes:
    """READ ``length`` bytes from ``address`` of one servo (no broadcast)."""
    _check_id(servo_id, broadcast=False)
    _check_byte("address", address)
    _check_byte("read length", length)
    if length == 0:
        raise InvalidInput("read length must be at least 1, got 0")
    return frame(servo_id, READ, (address, length))


def write(servo_id: int, address: int, data: bytes | Sequence[int]) -> bytes:
    """WRITE ``data`` starting at ``address``."""
    _check_byte("address", address)
    data = bytes(data)
    if not data:
        raise InvalidInput("write data must not be empty")
    return frame(servo_id, WRITE, bytes((address,)) + data)


def reg_write(servo_id: int, address: int, data: bytes | Sequence[int]) -> bytes:
    """REG_WRITE: like WRITE, applied on the next ACTION."""
    _check_byte("address", address)
    data = bytes(data)
    if not data:
        raise InvalidInput("reg_write data must not be empty")
    return frame(servo_id, REG_WRITE, bytes((address,)) + data)


def action(servo_id: int = BROADCAST_ID) -> bytes:
    """ACTION: apply the registered writes."""
    return frame(servo_id, ACTION)


def reset(servo_id: int) -> bytes:
    """FACTORY_RESET of one servo."""
    return frame(servo_id, RESET)


def sync_write(address: int, length: int, data: Mapping[int, bytes | Sequence[int]]) -> bytes:
    """SYNC_WRITE of ``length`` bytes at ``address`` to every ID in ``data``
    (broadcast, no reply)."""
    _check_byte("address", address)
    _check_byte("sync write length", length)
    if length == 0 or not data:
        raise InvalidInput(
            f"sync write needs length >= 1 and data, got length {length}, {len(data)} IDs"
        )
    params = bytearray((address, length))
    for servo_id, chunk in data.items():
        _check_id(servo_id, broadcast=False)
        chunk = bytes(chunk)
        if len(chunk) != length:
            raise InvalidInput(
                f"sync write data for ID {servo_id} has {len(chunk)} bytes, expected {length}"
            )
        params.append(servo_id)
        params += chunk
    return frame(BROADCAST_ID, SYNC_WRITE, params)


def bulk_read(requests: Sequence[tuple[int, int, int]]) -> bytes:
    """BULK_READ (MX only) of ``(id, address, length)`` triples, each ID at most once."""
    if not requests:
        raise InvalidInput("bulk read needs at least one (id, address, length) request")
    params = bytearray((0,))
    seen: set[int] = set()
    for servo_id, address, length in requests:
        _check_id(servo_id, broadcast=False)
        _check_byte("address", address)
        _check_byte("read length", length)
        if length == 0:
            raise InvalidInput(f"bulk read length for ID {servo_id} must be at least 1, got 0")
        if servo_id in seen:
            raise InvalidInput(f"bulk read lists servo ID {servo_id} more than once")
        seen.add(servo_id)
        params += bytes((length, servo_id, address))
    return frame(BROADCAST_ID, BULK_READ, params)


def status(servo_id: int, error: int = 0, params: bytes | Sequence[int] = b"") -> bytes:
    """A status packet, as a servo sends it."""
    return frame(servo_id, error, params)


class PacketDecoder:
    """Incremental decoder of Protocol 1.0 frames from a byte stream.

    Feed it bytes as they arrive; it returns every complete frame whose
    length and checksum are valid. Garbage before a header is discarded, and
    after a bad checksum the search restarts one byte past the bad header,
    so a valid frame hidden behind a false header is still found.
    """

    def __init__(self, max_params: int = MAX_PARAMS) -> None:
        #: Frames claiming more parameters are taken for false headers (the bus
        #: sets it to the largest reply it expects, so noise cannot stall it).
        self.max_params = max_params
        self._buf = bytearray()
        self.discarded_bytes = 0
        self.bad_checksums = 0

    @property
    def pending(self) -> int:
        """Bytes buffered, waiting for the rest of a frame."""
        return len(self._buf)

    def clear(self) -> None:
        """Forget any partial frame."""
        self._buf.clear()

    def feed(self, data: bytes) -> list[Packet]:
        """Append ``data`` and return the frames completed by it."""
        self._buf += data
        out: list[Packet] = []
        buf = self._buf
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a trailing 0xFF: it may be the first half of a header.
                keep = 1 if buf[-1:] == b"\xff" else 0
                self._drop(len(buf) - keep)
                break
            if start:
                self._drop(start)
            if len(buf) < 4:
                break
            servo_id, length = buf[2], buf[3]
            if servo_id == 0xFF or length < 2 or length - 2 > self.max_params:
                # FF FF FF ... or an impossible length: not a real header.
                self._drop(1)
                continue
            end = 4 + length
            if len(buf) < end:
                break
            body = bytes(buf[2:end - 1])
            if checksum(body) != buf[end - 1]:
                self.bad_checksums += 1
                self._drop(1)
                continue
            out.append(Packet(servo_id, body[2], body[3:]))
            del buf[:end]
        return out

    def _drop(self, n: int) -> None:
        if n > 0:
            del self._buf[:n]
            self.discarded_bytes += n
