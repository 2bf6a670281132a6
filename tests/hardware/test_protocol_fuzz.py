"""Fuzzing the packet decoder: any byte stream, in any split, never raises, never loses a
valid frame hidden in noise, and only returns frames with a valid checksum."""

from __future__ import annotations

import os

from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.hardware import protocol as p

#: OPTGRASP_FUZZ_SCALE=k runs k times the examples, drawn at random instead of the fixed set
SCALE = int(os.environ.get("OPTGRASP_FUZZ_SCALE", "1"))
EXAMPLES = 400 * SCALE


def _valid(pkt: p.Packet) -> bool:
    body = [pkt.id, len(pkt.params) + 2, pkt.code, *pkt.params]
    return p.frame(pkt.id, pkt.code, pkt.params)[-1] == p.checksum(body)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.binary(max_size=600), st.lists(st.integers(1, 64), max_size=20))
def test_any_bytes_in_any_split_decode_without_error(data, cuts):
    dec = p.PacketDecoder()
    out, i = [], 0
    for c in cuts:
        out += dec.feed(data[i:i + c])
        i += c
    out += dec.feed(data[i:])
    assert all(_valid(pkt) for pkt in out)
    assert dec.pending <= len(data)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.binary(max_size=80), st.integers(0, 253), st.integers(0, 255),
       st.binary(max_size=40), st.binary(max_size=80))
def test_a_status_frame_between_noise_is_found(before, sid, error, params, after):
    frame = p.status(sid, error, params)
    # as the bus does: no longer frame than the reply it waits for (with the default of 253
    # a false header in the noise that claims a long frame holds the real one back until
    # that many bytes have arrived)
    dec = p.PacketDecoder(max_params=len(params))
    got = dec.feed(before + frame + after)
    assert any(pkt.id == sid and pkt.code == error and pkt.params == params for pkt in got)
