from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.errors import BusError, BusTimeout, InvalidInput, ServoError
from optgrasp.hardware.bus import DynamixelBus, PortError, ftdi_latency_timer_ms
from optgrasp.hardware.sim import Fault

ARM_IDS = [1, 3, 4, 5, 6, 7, 8, 2]


def test_every_servo_answers_at_its_id(bus, servo_map) -> None:
    for sid, model in servo_map.models().items():
        bus.ping(sid)
        number = bus.read_int(sid, 0, 2)
        assert number == {"MX-106": 320, "MX-64": 310, "MX-28": 29}[model]


def test_write_read_round_trip(bus, chain) -> None:
    bus.write_int(4, 25, 1, 1)
    assert bus.read(4, 25, 1) == b"\x01"
    bus.write(4, 32, (123).to_bytes(2, "little"))
    assert bus.read_int(4, 32, 2) == 123
    bus.reg_write(4, 34, (500).to_bytes(2, "little"))
    assert bus.read_int(4, 34, 2) == 1023
    bus.action()
    assert bus.read_int(4, 34, 2) == 500


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(1100, 3000), min_size=8, max_size=8))
def test_sync_write_then_bulk_read(bus, chain, goals: list[int]) -> None:
    bus.sync_write(30, 2, {sid: g.to_bytes(2, "little")  # eight goals drawn, seven sent
                           for sid, g in zip(ARM_IDS[:7], goals, strict=False)})
    got = bus.bulk_read([(sid, 30, 2) for sid in ARM_IDS[:7]])
    assert [int.from_bytes(got[sid], "little") for sid in ARM_IDS[:7]] == goals[:7]
    state = bus.bulk_read([(sid, 36, 6) for sid in ARM_IDS])
    assert set(state) == set(ARM_IDS) and all(len(v) == 6 for v in state.values())
    assert [g.ticks for g in chain.goal_log[-7:]] == goals[:7]


def test_timeout_scales_with_bytes_and_baud(chain) -> None:
    with DynamixelBus(chain.port, 57_600, latency_s=0.001, return_delay_s=0.0,
                      margin_s=0.0) as slow:
        assert slow.timeout_for(8, 8) == pytest.approx(0.001 + 16 * 10 / 57_600)
        assert slow.wire_time(100) == pytest.approx(100 * 10 / 57_600)
    with DynamixelBus(chain.port, 1_000_000, latency_s=0.001, return_delay_s=0.0005,
                      margin_s=0.0) as fast:
        assert fast.timeout_for(8, 24, 3) == pytest.approx(0.001 + 32e-5 + 3 * 0.0005)


@pytest.mark.parametrize("fault", [Fault.DROP, Fault.BAD_CHECKSUM, Fault.LATE])
def test_transient_faults_are_retried(bus, chain, fault: Fault) -> None:
    chain.inject(4, fault, count=2)  # an MX-64, the model with occasional bad replies
    assert bus.read_int(4, 0, 2) == 310
    stats = bus.stats()
    assert stats.retries == 2 and stats.timeouts == 0
    if fault is Fault.BAD_CHECKSUM:
        assert stats.bad_checksums == 2


def test_bulk_read_retries_a_dropped_reply(bus, chain) -> None:
    chain.inject(7, Fault.DROP)
    got = bus.bulk_read([(sid, 36, 2) for sid in ARM_IDS])
    assert len(got) == 8 and bus.stats().retries == 1


@pytest.mark.parametrize(("fault", "detail"), [(Fault.DROP, "no reply"),
                                               (Fault.BAD_CHECKSUM, "bad checksum discarded")])
def test_persistent_faults_end_in_bus_timeout_naming_the_id(bus, chain, fault: Fault,
                                                             detail: str) -> None:
    chain.inject(6, fault, count=3)
    with pytest.raises(BusTimeout,
                       match=rf"servo ID 6 within .* 3 attempt\(s\); .*{detail}") as info:
        bus.read(6, 36, 2)
    assert info.value.servo_id == 6
    assert bus.stats().retries == 2
    assert bus.read_int(6, 0, 2) == 320  # the bus recovers


def test_bulk_read_timeout_names_the_missing_servo(bus, chain) -> None:
    chain.inject(4, Fault.DROP, count=3)
    with pytest.raises(BusTimeout, match="servo ID 4"):
        bus.bulk_read([(sid, 36, 2) for sid in ARM_IDS])


@pytest.mark.parametrize(("fault", "names"), [(Fault.OVERLOAD, r"0x20 \(overload\)"),
                                              (Fault.OVERHEATING, r"0x04 \(overheating\)")])
def test_error_bits_raise_servo_error(bus, chain, fault: Fault, names: str) -> None:
    chain.inject(3, fault)
    with pytest.raises(ServoError, match=rf"servo ID 3 reported error {names}") as info:
        bus.bulk_read([(sid, 36, 2) for sid in ARM_IDS])
    assert info.value.servo_id == 3
    assert bus.stats().retries == 0  # an error report is an answer, not retried


def test_angle_limit_error_on_write(bus, chain) -> None:
    bus.write_int(1, 8, 2, 3000)
    with pytest.raises(ServoError, match="angle limit"):
        bus.write_int(1, 30, 2, 3500)


def test_no_servo_answering(bus) -> None:
    with pytest.raises(BusTimeout, match="no status packet from servo ID 42"):
        bus.ping(42)


def test_port_that_does_not_exist() -> None:
    with pytest.raises(PortError, match="cannot open serial port '/dev/optgrasp-nope'"):
        DynamixelBus("/dev/optgrasp-nope")
    assert issubclass(PortError, BusError) and issubclass(PortError, InvalidInput)
    assert ftdi_latency_timer_ms("/dev/optgrasp-nope") is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"baudrate": 0}, "baudrate must be a positive integer"),
     ({"retries": -1}, "retries must be a non-negative integer"),
     ({"latency_s": -0.1}, "latency_s must be in"),
     ({"margin_s": float("nan")}, "margin_s must be in"),
     ({"status_return_level": 3}, "status_return_level must be 0, 1 or 2")],
)
def test_bad_bus_arguments(chain, kwargs, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        DynamixelBus(chain.port, **kwargs)


def test_bad_instruction_arguments_send_nothing(bus) -> None:
    with pytest.raises(InvalidInput, match="ID 1 more than once"):
        bus.bulk_read([(1, 36, 2), (1, 38, 2)])
    with pytest.raises(InvalidInput, match="does not fit a 2-byte register"):
        bus.write_int(1, 30, 2, 70000)
    assert bus.stats().bytes_sent == 0


def test_port_must_be_a_path() -> None:
    for bad in (None, "", 3):
        with pytest.raises(InvalidInput, match="port must be a device path"):
            DynamixelBus(bad)  # type: ignore[arg-type]


def test_ftdi_latency_timer_sets_the_default_latency(chain, monkeypatch, caplog) -> None:
    import optgrasp.hardware.bus as busmod

    monkeypatch.setattr(busmod, "ftdi_latency_timer_ms", lambda port: 16)
    with caplog.at_level("WARNING"), DynamixelBus(chain.port) as b:
        assert b.latency_s == pytest.approx(0.016)
    assert "latency timer" in caplog.text and "16 ms" in caplog.text
    monkeypatch.setattr(busmod, "ftdi_latency_timer_ms", lambda port: None)
    with DynamixelBus(chain.port) as b:
        assert b.latency_s == busmod.DEFAULT_LATENCY_S


def test_chain_gone_mid_use_is_a_bus_error(servo_map) -> None:
    from optgrasp.hardware.sim import SimulatedChain

    sim = SimulatedChain(servo_map).start()
    with DynamixelBus(sim.port, latency_s=0.03) as b:
        b.ping(1)
        sim.close()
        with pytest.raises(BusError, match="serial port .* failed"):
            b.ping(1)


def test_closed_bus(chain) -> None:
    b = DynamixelBus(chain.port, latency_s=0.03)
    b.close()
    assert not b.is_open
    with pytest.raises(BusError, match="is closed"):
        b.ping(1)
