from __future__ import annotations

import os
import select
import threading
import time
from collections.abc import Iterator

import pytest
import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.hardware import protocol as p
from optgrasp.hardware.servos import MODELS, RPM_PER_SPEED_UNIT
from optgrasp.hardware.sim import Fault, ServoSpec, SimulatedChain
from optgrasp.hardware.sim_servo import SimServo


class Raw:
    """A bare serial client: send bytes, collect decoded replies."""

    def __init__(self, port: str) -> None:
        self.ser = serial.Serial(port, 1_000_000, timeout=0)
        self.dec = p.PacketDecoder()
        self.raw = bytearray()

    def send(self, data: bytes) -> None:
        self.ser.write(data)

    def replies(self, n: int, timeout: float = 1.0) -> list[p.Packet]:
        out: list[p.Packet] = []
        end = time.monotonic() + timeout
        while len(out) < n and time.monotonic() < end:
            ready, _, _ = select.select([self.ser.fileno()], [], [],
                                        max(0.0, end - time.monotonic()))
            if ready:
                data = self.ser.read(max(1, self.ser.in_waiting))
                self.raw += data
                out += self.dec.feed(data)
        return out

    def close(self) -> None:
        self.ser.close()


@pytest.fixture
def one() -> Iterator[tuple[SimulatedChain, Raw]]:
    with SimulatedChain([ServoSpec(1, "MX-106")], late_s=0.3) as sim:
        raw = Raw(sim.port)
        yield sim, raw
        raw.close()


def wait_for(cond, timeout: float = 3.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return cond()


# --- byte-exact answers -----------------------------------------------------------------

def test_ping_and_read_temperature_byte_exact(one) -> None:
    _, raw = one
    raw.send(bytes.fromhex("FF FF 01 02 01 FB"))
    raw.replies(1)
    assert bytes(raw.raw) == bytes.fromhex("FF FF 01 02 00 FC")
    raw.raw.clear()
    raw.send(bytes.fromhex("FF FF 01 04 02 2B 01 CC"))
    raw.replies(1)
    assert bytes(raw.raw) == bytes.fromhex("FF FF 01 03 00 20 DB")


def test_broadcast_write_of_id_gets_no_reply_and_renumbers() -> None:
    with SimulatedChain([ServoSpec(7, "MX-28")]) as sim:
        raw = Raw(sim.port)
        raw.send(bytes.fromhex("FF FF FE 04 03 03 01 F6"))
        raw.send(p.ping(1))
        (reply,) = raw.replies(1)
        assert reply.id == 1 and sim.servo(1).model.name == "MX-28"
        raw.close()


def test_bulk_read_answers_in_order(chain) -> None:
    raw = Raw(chain.port)
    raw.send(p.bulk_read([(4, 0, 2), (1, 0, 2), (8, 36, 2)]))
    replies = raw.replies(3)
    assert [r.id for r in replies] == [4, 1, 8]
    assert [int.from_bytes(r.params, "little") for r in replies[:2]] == [310, 320]
    assert int.from_bytes(replies[2].params, "little") == 2048
    raw.close()


def test_default_chain_is_justinas_ten_servos(servo_map) -> None:
    sim = SimulatedChain()
    names = sorted(s.model.name for s in sim.servos)
    assert names == ["MX-106"] * 5 + ["MX-28"] * 3 + ["MX-64"] * 2
    assert sorted(s.id for s in sim.servos) == sorted(servo_map.all_ids)
    slave = sim.servo(servo_map.joints[0].slave.id)
    assert slave.is_slave and slave.get("drive_mode") == 0x03


# --- motion model (deterministic steps) --------------------------------------------------

def test_motion_toward_goal_at_moving_speed() -> None:
    servo = SimServo(MODELS["MX-64"], 1, 2048)
    servo.write(32, (100).to_bytes(2, "little"))
    servo.write(30, (2348).to_bytes(2, "little"))
    assert servo.get("torque_enable") == 1  # a goal write turns the torque on
    servo.step(0.1)
    speed = 100 * RPM_PER_SPEED_UNIT * 4096 / 60
    assert servo.position == pytest.approx(2048 + 0.1 * speed)
    assert servo.read(46, 1) == b"\x01"
    for _ in range(20):
        servo.step(0.1)
    assert servo.position == 2348 and servo.read(46, 1) == b"\x00"
    assert int.from_bytes(servo.read(36, 2), "little") == 2348


def test_zero_speed_means_no_load_speed_and_torque_off_means_still() -> None:
    servo = SimServo(MODELS["MX-28"], 1, 2048)
    servo.write(30, (3000).to_bytes(2, "little"))
    servo.step(0.01)
    assert servo.position == pytest.approx(2048 + 0.01 * 55 * 4096 / 60)
    servo.write(24, b"\x00")
    before = servo.position
    servo.step(0.1)
    assert servo.position == before


def test_slave_follows_master_mirrored() -> None:
    master, slave = SimServo(MODELS["MX-106"], 1, 2048), SimServo(MODELS["MX-106"], 2, 2048)
    slave.set("drive_mode", 0x03)
    master.position = 2300.0
    slave.write(30, (100).to_bytes(2, "little"))  # ignored by a slave
    slave.follow(master)
    assert slave.position == 4096 - 2300
    slave.set("drive_mode", 0x02)
    slave.follow(master)
    assert slave.position == 2300


def test_slave_follows_in_the_chain(chain, servo_map) -> None:
    raw = Raw(chain.port)
    j1 = servo_map.joints[0]
    raw.send(p.write(j1.id, 30, (2200).to_bytes(2, "little")))
    raw.replies(1)

    def slave_pos() -> float:
        with chain.lock:
            return chain.servo(j1.slave.id).position
    assert wait_for(lambda: slave_pos() == 4096 - 2200)
    raw.close()


# --- goal log and limits ----------------------------------------------------------------------

def test_goal_log_records_every_goal_and_refusals(one) -> None:
    sim, raw = one
    with sim.lock:
        sim.servo(1).set("ccw_angle_limit", 3000)
    raw.send(p.sync_write(30, 2, {1: (2500).to_bytes(2, "little")}))
    raw.send(p.write(1, 30, (3500).to_bytes(2, "little")))
    (reply,) = raw.replies(1)
    assert reply.error == 0x02  # angle limit
    log = sim.goal_log
    assert [(g.servo_id, g.ticks, g.accepted) for g in log] == [(1, 2500, True), (1, 3500, False)]
    with sim.lock:
        assert sim.servo(1).get("goal_position") == 2500


# --- instructions and errors -----------------------------------------------------------------

def test_reg_write_action_reset_and_errors(one) -> None:
    sim, raw = one
    raw.send(p.reg_write(1, 25, [1]))
    assert raw.replies(1)[0].error == 0
    with sim.lock:
        assert sim.servo(1).get("led") == 0
    raw.send(p.read(1, 44, 1))
    assert raw.replies(1)[0].params == b"\x01"  # registered
    raw.send(p.action())
    assert wait_for(lambda: sim.servo(1).get("led") == 1)
    raw.send(p.action(1))
    assert raw.replies(1)[0].error == 0x40  # nothing registered
    raw.send(p.frame(1, 0x55))
    assert raw.replies(1)[0].error == 0x40
    raw.send(p.read(1, 80, 4))
    assert raw.replies(1)[0].error == 0x08
    raw.send(p.write(1, 36, [0, 0]))  # present position is read-only
    assert raw.replies(1)[0].error == 0x08
    raw.send(p.write(1, 5, [0]))
    raw.replies(1)
    raw.send(p.reset(1))
    raw.replies(1)
    with sim.lock:
        assert sim.servo(1).get("return_delay_time") == 250 and sim.servo(1).id == 1


def test_status_return_level(one) -> None:
    sim, raw = one
    raw.send(p.write(1, 16, [1]))
    raw.replies(1)
    raw.send(p.write(1, 25, [1]))
    raw.send(p.read(1, 25, 1))
    (reply,) = raw.replies(1)
    assert reply.params == b"\x01" and raw.replies(1, timeout=0.05) == []


# --- faults ------------------------------------------------------------------------------------

def test_drop_and_bad_checksum(one) -> None:
    sim, raw = one
    sim.inject(1, Fault.DROP)
    raw.send(p.ping(1))
    assert raw.replies(1, timeout=0.1) == []
    sim.inject(1, "bad_checksum", count=2)
    raw.send(p.ping(1))
    raw.send(p.ping(1))
    raw.send(p.ping(1))
    assert len(raw.replies(3, timeout=0.3)) == 1
    assert raw.dec.bad_checksums == 2


def test_late_reply_comes_after_a_later_one(one) -> None:
    sim, raw = one
    sim.inject(1, Fault.LATE)
    raw.send(p.read(1, 3, 1))
    raw.send(p.ping(1))
    first, second = raw.replies(2, timeout=2.0)
    assert first.params == b"" and second.params == b"\x01"


def test_overload_persists_and_shuts_torque(one) -> None:
    sim, raw = one
    raw.send(p.write(1, 30, (2100).to_bytes(2, "little")))
    raw.replies(1)
    sim.inject(1, Fault.OVERLOAD)
    sim.inject(1, Fault.OVERHEATING)
    for _ in range(2):
        raw.send(p.ping(1))
        assert raw.replies(1)[0].error == 0x24
    assert wait_for(lambda: sim.servo(1).get("torque_enable") == 0)
    sim.clear_faults()
    raw.send(p.ping(1))
    assert raw.replies(1)[0].error == 0


def test_wire_time_emulation_delays_replies() -> None:
    with SimulatedChain([ServoSpec(1, "MX-28")], baudrate=9600, wire_time=True) as sim:
        raw = Raw(sim.port)
        raw.send(p.ping(1))
        start = time.monotonic()
        raw.replies(1)
        # 6 bytes in + 6 bytes out at 10 bits per byte, plus the 500 us return delay
        assert time.monotonic() - start >= 12 * 10 / 9600
        raw.close()


instructions = st.sampled_from([p.PING, p.READ, p.WRITE, p.REG_WRITE, p.ACTION, p.RESET,
                                p.SYNC_WRITE, p.BULK_READ, 0x00, 0x7F])


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from([1, 2, 3, p.BROADCAST_ID, 200]), instructions,
                          st.binary(max_size=30)), min_size=1, max_size=8))
def test_random_instructions_never_kill_the_chain(one, packets) -> None:
    sim, raw = one
    for sid, code, prm in packets:
        if code in (p.WRITE, p.REG_WRITE, p.SYNC_WRITE) and prm[:1] == b"\x03":
            continue  # renumbering is tested on its own
        raw.send(p.frame(sid, code, prm))
    raw.send(p.read(1, 0, 2))
    end = time.monotonic() + 2.0
    found = False
    while not found and time.monotonic() < end:
        found = any(r.id == 1 and r.params == b"\x40\x01" for r in raw.replies(1, timeout=0.1))
    assert found  # the chain still answers: model number 320


# --- lifecycle and bad input -------------------------------------------------------------------

def test_clean_shutdown_leaks_no_fds_or_threads() -> None:
    fds = len(os.listdir("/proc/self/fd"))
    threads = threading.active_count()
    for _ in range(3):
        with SimulatedChain() as sim:
            raw = Raw(sim.port)
            raw.send(p.ping(1))
            assert raw.replies(1)
            raw.close()
    assert len(os.listdir("/proc/self/fd")) == fds
    assert threading.active_count() == threads


def test_bad_input() -> None:
    with pytest.raises(InvalidInput, match="at least one servo"):
        SimulatedChain([])
    with pytest.raises(InvalidInput, match="duplicate servo IDs"):
        SimulatedChain([ServoSpec(1, "MX-28"), ServoSpec(1, "MX-64")])
    with pytest.raises(InvalidInput, match="unknown servo model 'MX-12'"):
        SimulatedChain([ServoSpec(1, "MX-12")])
    with pytest.raises(InvalidInput, match="baudrate must be positive"):
        SimulatedChain([ServoSpec(1, "MX-28")], baudrate=-5)
    sim = SimulatedChain([ServoSpec(1, "MX-28")])
    with pytest.raises(InvalidInput, match="unknown fault 'melt'"):
        sim.inject(1, "melt")
    with pytest.raises(InvalidInput, match="fault count must be at least 1, got 0"):
        sim.inject(1, Fault.DROP, count=0)
    with pytest.raises(InvalidInput, match="no simulated servo with ID 9"):
        sim.inject(9, Fault.DROP)
