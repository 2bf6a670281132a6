from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.hardware import protocol as p


def hx(s: str) -> bytes:
    return bytes.fromhex(s)


# --- the manual's byte examples -------------------------------------------------------

def test_ping_example() -> None:
    assert p.ping(1) == hx("FF FF 01 02 01 FB")
    assert p.PacketDecoder().feed(hx("FF FF 01 02 00 FC")) == [p.Packet(1, 0, b"")]


def test_read_temperature_example() -> None:
    assert p.read(1, 43, 1) == hx("FF FF 01 04 02 2B 01 CC")
    (reply,) = p.PacketDecoder().feed(hx("FF FF 01 03 00 20 DB"))
    assert reply.id == 1 and reply.error == 0 and reply.params == bytes([32])


def test_write_id_broadcast_example() -> None:
    assert p.write(p.BROADCAST_ID, 3, [1]) == hx("FF FF FE 04 03 03 01 F6")


def test_sync_write_example() -> None:
    pkt = p.sync_write(0x1E, 4, {0: [0x10, 0x00, 0x50, 0x01], 1: [0x20, 0x02, 0x60, 0x03]})
    assert pkt == hx("FF FF FE 0E 83 1E 04 00 10 00 50 01 01 20 02 60 03 67")


def test_bulk_read_example() -> None:
    assert p.bulk_read([(1, 30, 2), (2, 36, 2)]) == hx("FF FF FE 09 92 00 02 01 1E 02 02 24 1D")
    replies = p.PacketDecoder().feed(hx("FF FF 01 04 00 00 80 7A FF FF 02 04 00 00 80 79"))
    assert replies == [p.Packet(1, 0, hx("00 80")), p.Packet(2, 0, hx("00 80"))]


def test_status_with_overload_and_overheating() -> None:
    (reply,) = p.PacketDecoder().feed(hx("FF FF 01 02 24 D8"))
    assert reply.error == 0x24
    assert p.status(1, 0x24) == hx("FF FF 01 02 24 D8")


def test_other_instructions() -> None:
    assert p.reg_write(1, 30, [0, 2]) == p.frame(1, p.REG_WRITE, [30, 0, 2])
    assert p.action() == p.frame(p.BROADCAST_ID, p.ACTION)
    assert p.reset(1) == hx("FF FF 01 02 06 F6")


# --- decoder behaviour ------------------------------------------------------------------

def test_decoder_resynchronises_after_garbage_and_bad_checksum() -> None:
    dec = p.PacketDecoder()
    bad = bytearray(p.status(3, 0, b"\x10\x20"))
    bad[-1] ^= 1
    stream = b"\x00\x13\xff" + bytes(bad) + b"\xff\xff\xff" + p.status(4, 0, b"\x01")
    assert dec.feed(stream) == [p.Packet(4, 0, b"\x01")]
    assert dec.bad_checksums == 1
    assert dec.discarded_bytes > 0


def test_decoder_handles_packets_split_across_feeds() -> None:
    dec = p.PacketDecoder()
    data = p.status(7, 0, b"\x01\x02\x03") + p.ping(9)
    out = []
    for byte in data:
        out += dec.feed(bytes([byte]))
    assert out == [p.Packet(7, 0, b"\x01\x02\x03"), p.Packet(9, p.PING, b"")]
    assert dec.pending == 0


def test_decoder_decodes_instruction_packets() -> None:
    pkt = p.sync_write(30, 2, {1: b"\x00\x08", 3: b"\x10\x08"})
    (got,) = p.PacketDecoder().feed(pkt)
    assert got.id == p.BROADCAST_ID and got.code == p.SYNC_WRITE
    assert got.params == bytes([30, 2, 1, 0, 8, 3, 0x10, 8])


# --- bad input ------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: p.ping(256), "servo id"),
        (lambda: p.ping(-1), "servo id"),
        (lambda: p.read(p.BROADCAST_ID, 0, 2), "servo id"),
        (lambda: p.read(1, 300, 2), "address"),
        (lambda: p.read(1, 0, 0), "read length"),
        (lambda: p.write(1, 30, b""), "must not be empty"),
        (lambda: p.frame(1, 2, bytes(254)), "at most 253"),
        (lambda: p.frame(1, 2, [1, 999]), "parameters must be bytes"),
        (lambda: p.sync_write(30, 2, {1: b"\x00"}), "ID 1 has 1 bytes, expected 2"),
        (lambda: p.sync_write(30, 2, {}), "sync write needs"),
        (lambda: p.bulk_read([]), "at least one"),
        (lambda: p.bulk_read([(1, 36, 2), (1, 38, 2)]), "ID 1 more than once"),
        (lambda: p.bulk_read([(1, 36, 0)]), "at least 1"),
        (lambda: p.ping(True), "servo id"),
    ],
)
def test_bad_input_is_named(call, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        call()


# --- properties -------------------------------------------------------------------------

ids = st.integers(0, p.BROADCAST_ID)
params = st.binary(max_size=p.MAX_PARAMS)


@given(ids, st.integers(0, 255), params)
def test_frame_round_trip(servo_id: int, code: int, prm: bytes) -> None:
    pkt = p.frame(servo_id, code, prm)
    assert len(pkt) == len(prm) + 6 and pkt[3] == len(prm) + 2
    assert p.PacketDecoder().feed(pkt) == [p.Packet(servo_id, code, prm)]
    assert p.Packet(servo_id, code, prm).encode() == pkt


@given(st.dictionaries(st.integers(0, p.MAX_ID), st.binary(min_size=3, max_size=3),
                       min_size=1, max_size=20),
       st.integers(0, 255))
def test_sync_write_round_trip(data: dict[int, bytes], address: int) -> None:
    pkt = p.sync_write(address, 3, data)
    assert pkt[3] == (3 + 1) * len(data) + 4
    (got,) = p.PacketDecoder().feed(pkt)
    body = got.params[2:]
    assert {body[i]: body[i + 1:i + 4] for i in range(0, len(body), 4)} == data


@given(st.lists(st.tuples(st.integers(0, p.MAX_ID), st.integers(0, 255), st.integers(1, 255)),
                min_size=1, max_size=30, unique_by=lambda r: r[0]))
def test_bulk_read_round_trip(requests: list[tuple[int, int, int]]) -> None:
    pkt = p.bulk_read(requests)
    assert pkt[3] == 3 * len(requests) + 3
    (got,) = p.PacketDecoder().feed(pkt)
    prm = got.params[1:]
    assert [(prm[i + 1], prm[i + 2], prm[i]) for i in range(0, len(prm), 3)] == requests


@settings(max_examples=300)
@given(st.binary(max_size=600), st.lists(st.integers(1, 64), max_size=20))
def test_random_bytes_never_crash_nor_yield_bad_packets(data: bytes, cuts: list[int]) -> None:
    dec = p.PacketDecoder()
    out: list[p.Packet] = []
    pos = 0
    for n in cuts + [len(data)]:
        out += dec.feed(data[pos:pos + n])
        pos += n
    for pkt in out:
        body = bytes((pkt.id, len(pkt.params) + 2, pkt.code)) + pkt.params
        assert pkt.id != 0xFF
        assert pkt.encode()[-1] == p.checksum(body)
        assert pkt.encode() in data


no_ff = st.binary(max_size=100).map(lambda b: b.replace(b"\xff", b"\x00"))


@given(no_ff, st.integers(0, 254), st.integers(1, 100), ids, st.binary(max_size=40))
def test_valid_packet_found_after_garbage_and_false_header(
    garbage: bytes, false_id: int, extra: int, servo_id: int, prm: bytes
) -> None:
    pkt = p.frame(servo_id, 0, prm)
    dec = p.PacketDecoder(max_params=len(prm))
    # A header claiming more parameters than expected, as line noise would.
    false_header = bytes((0xFF, 0xFF, false_id, len(prm) + 2 + extra))
    out = dec.feed(garbage + false_header + pkt)
    assert out[-1] == p.Packet(servo_id, 0, prm)
    assert dec.pending == 0


def test_false_header_with_long_length_waits_without_max_params() -> None:
    pkt = p.status(1, 0, b"\x01")
    assert p.PacketDecoder().feed(b"\xff\xff\x05\xf0" + pkt) == []
    assert (p.PacketDecoder(max_params=1).feed(b"\xff\xff\x05\xf0" + pkt)
            == [p.Packet(1, 0, b"\x01")])
