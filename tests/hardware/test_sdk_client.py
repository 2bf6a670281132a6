"""ROBOTIS's own dynamixel-sdk as an independent client of the simulated chain."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from optgrasp.hardware.sim import SimulatedChain

sdk = pytest.importorskip("dynamixel_sdk")

MODEL_NUMBERS = {"MX-106": 320, "MX-64": 310, "MX-28": 29}


#: the SDK's latency timer (ms) for these tests: its default of 16 ms gives a reply 34 ms,
#: which a loaded machine can miss; the timeout is twice this plus 2 ms
LOADED_LATENCY_MS = 250


@pytest.fixture
def client(chain: SimulatedChain, monkeypatch) -> Iterator[tuple[object, object]]:
    monkeypatch.setattr(sdk.port_handler, "LATENCY_TIMER", LOADED_LATENCY_MS)
    port = sdk.PortHandler(chain.port)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield port, sdk.PacketHandler(1.0)
    port.closePort()


def test_ping_every_servo(client, servo_map) -> None:
    port, ph = client
    for sid, model in servo_map.models().items():
        number, result, error = ph.ping(port, sid)
        assert (number, result, error) == (MODEL_NUMBERS[model], sdk.COMM_SUCCESS, 0)
    _, result, _ = ph.ping(port, 77)
    assert result == sdk.COMM_RX_TIMEOUT


def test_read_and_write(client, chain) -> None:
    port, ph = client
    assert ph.read1ByteTxRx(port, 4, 43) == (32, sdk.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 4, 25, 1) == (sdk.COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 4, 25) == (1, sdk.COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 4, 30, 2222) == (sdk.COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 4, 30) == (2222, sdk.COMM_SUCCESS, 0)
    assert chain.goal_log[-1].servo_id == 4 and chain.goal_log[-1].ticks == 2222
    # a goal beyond the CCW limit comes back with the angle-limit bit
    assert ph.write2ByteTxRx(port, 4, 8, 3000) == (sdk.COMM_SUCCESS, 0)
    result, error = ph.write2ByteTxRx(port, 4, 30, 3500)
    assert result == sdk.COMM_SUCCESS and error == 0x02


def test_sync_write_then_bulk_read(client, chain) -> None:
    port, ph = client
    ids = [1, 3, 4, 5, 6, 7, 8]
    group = sdk.GroupSyncWrite(port, ph, 30, 2)
    for k, sid in enumerate(ids):
        assert group.addParam(sid, list((2000 + 10 * k).to_bytes(2, "little")))
    assert group.txPacket() == sdk.COMM_SUCCESS
    # GroupBulkRead.txPacket passes a wrong argument count for Protocol 1.0: call bulkReadTx.
    param = []
    for sid in ids:
        param += [2, sid, 30]
    assert ph.bulkReadTx(port, param, len(param)) == sdk.COMM_SUCCESS
    for k, sid in enumerate(ids):
        data, result, error = ph.readRx(port, sid, 2)
        assert (result, error) == (sdk.COMM_SUCCESS, 0)
        assert int.from_bytes(bytes(data), "little") == 2000 + 10 * k
    goals = {g.servo_id: g.ticks for g in chain.goal_log}
    assert [goals[sid] for sid in ids] == [2000 + 10 * k for k in range(len(ids))]


def test_the_servos_move_for_the_sdk(client) -> None:
    port, ph = client
    ph.write2ByteTxRx(port, 7, 30, 2148)
    end = time.monotonic() + 3.0
    while time.monotonic() < end and ph.read2ByteTxRx(port, 7, 36)[0] != 2148:
        time.sleep(0.01)
    assert ph.read2ByteTxRx(port, 7, 36) == (2148, sdk.COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 7, 46)[0] == 0
