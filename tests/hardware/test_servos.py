from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.hardware import servos as sv


def test_model_numbers_and_names() -> None:
    assert ({m.name: m.model_number for m in sv.MODELS.values()}
            == {"MX-106": 320, "MX-64": 310, "MX-28": 29})
    assert sv.model_name(310) == "MX-64"
    assert sv.model_name(12) == "unknown model 12"
    assert sv.MODELS_BY_NUMBER[320].name == "MX-106"


def test_control_table_addresses() -> None:
    for model in sv.MODELS.values():
        t = model.table
        expect = {"model_number": (0, 2), "id": (3, 1), "baud_rate": (4, 1),
                  "return_delay_time": (5, 1), "cw_angle_limit": (6, 2),
                  "ccw_angle_limit": (8, 2), "torque_enable": (24, 1),
                  "goal_position": (30, 2), "moving_speed": (32, 2), "torque_limit": (34, 2),
                  "present_position": (36, 2), "present_speed": (38, 2), "present_load": (40, 2),
                  "present_voltage": (42, 1), "present_temperature": (43, 1), "moving": (46, 1),
                  "goal_acceleration": (73, 1), "d_gain": (26, 1), "i_gain": (27, 1),
                  "p_gain": (28, 1)}
        assert {k: (t[k].address, t[k].size) for k in expect} == expect
        regs = sorted(t.values(), key=lambda r: r.address)
        for a, b in zip(regs, regs[1:], strict=False):  # consecutive pairs
            assert a.address + a.size <= b.address, (model.name, a.name, b.name)
    assert sv.MODELS["MX-106"].has_drive_mode
    assert sv.MODELS["MX-106"].table["drive_mode"].address == 10
    assert not sv.MODELS["MX-64"].has_drive_mode
    assert "current" in sv.MODELS["MX-64"].table and "goal_torque" not in sv.MODELS["MX-28"].table
    assert sv.MODELS["MX-28"].at(30).name == "goal_position" and sv.MODELS["MX-28"].at(1) is None


def test_unknown_model_and_register() -> None:
    with pytest.raises(InvalidInput, match="unknown servo model 'AX-12'"):
        sv.get_model("AX-12")
    with pytest.raises(InvalidInput, match="MX-28 has no register 'drive_mode'"):
        sv.MODELS["MX-28"].register("drive_mode")


def test_tick_scale() -> None:
    assert sv.rad_to_ticks(0.0) == 2048
    assert sv.rad_to_ticks(math.pi / 2) == 3072
    assert sv.rad_to_ticks(math.pi / 2, -1) == 1024
    assert sv.rad_to_ticks(0.0, 1, 2100) == 2100
    assert math.degrees(sv.RAD_PER_TICK) == pytest.approx(0.088, abs=1e-3)


@given(st.floats(-1.4, 1.4), st.sampled_from([1, -1]), st.integers(1500, 2600))
def test_ticks_round_trip(q: float, direction: int, zero: int) -> None:
    ticks = sv.rad_to_ticks(q, direction, zero)
    assert abs(sv.ticks_to_rad(ticks, direction, zero) - q) <= sv.RAD_PER_TICK / 2 + 1e-12
    assert sv.rad_to_ticks(sv.ticks_to_rad(ticks, direction, zero), direction, zero) == ticks


def test_ticks_out_of_range() -> None:
    with pytest.raises(InvalidInput, match="outside ticks 0..4095"):
        sv.rad_to_ticks(3.5)
    with pytest.raises(InvalidInput, match="outside ticks"):
        sv.rad_to_ticks([0.0, float("nan")])


def test_speed_units() -> None:
    assert sv.rad_s_to_speed(0.0) == 1  # 0 would mean "no speed control"
    unit = 0.114 * 2 * math.pi / 60
    assert sv.rad_s_to_speed(100 * unit) == 100
    assert sv.speed_to_rad_s(100) == pytest.approx(100 * unit)
    assert sv.speed_to_rad_s(1024 + 100) == pytest.approx(-100 * unit)
    assert sv.speed_to_rad_s(1024 + 100, -1) == pytest.approx(100 * unit)
    with pytest.raises(InvalidInput, match="exceed 1023 units"):
        sv.rad_s_to_speed(20.0)


@given(st.integers(-1023, 1023))
def test_signed_register_round_trip(v: int) -> None:
    reg = int(sv.signed_to_register(v))
    assert 0 <= reg < 2048
    assert sv.load_to_fraction(reg) == pytest.approx(v * 0.001)
    assert sv.speed_to_rad_s(reg) == pytest.approx(v * sv.RAD_S_PER_SPEED_UNIT)


def test_torque_limit_fraction() -> None:
    assert sv.fraction_to_torque_limit(1.0) == 1023
    assert sv.fraction_to_torque_limit(0.0) == 0
    for bad in (-0.1, 1.5, float("nan"), "x"):
        with pytest.raises(InvalidInput, match="torque limit must be a fraction"):
            sv.fraction_to_torque_limit(bad)  # type: ignore[arg-type]


def test_vectorised_conversions() -> None:
    q = np.array([0.1, -0.2, 0.3])
    ticks = sv.rad_to_ticks(q, np.array([1, -1, 1]), np.array([2048, 2000, 1900]))
    assert ticks.shape == (3,)
    np.testing.assert_allclose(sv.ticks_to_rad(ticks, [1, -1, 1], [2048, 2000, 1900]), q,
                               atol=sv.RAD_PER_TICK)


def test_shared_registers_are_looked_up_by_name_in_the_control_tables():
    from optgrasp.hardware.servos import MODELS, shared_register

    goal = shared_register("goal_position")
    assert (goal.address, goal.size) == (30, 2)
    assert all(m.register("goal_position").address == goal.address for m in MODELS.values())
    assert shared_register("drive_mode").address == 10  # only the models that have one
    with pytest.raises(InvalidInput, match="no servo model has a register 'goal_speed'"):
        shared_register("goal_speed")


def test_shared_register_refuses_models_that_disagree(monkeypatch):
    from dataclasses import replace

    base = sv.MODELS[next(iter(sv.MODELS))]
    odd_table = dict(base.table, goal_position=sv.Register("goal_position", 31, 2, True, False))
    odd = replace(base, name="odd", model_number=9999, table=odd_table)
    monkeypatch.setitem(sv.MODELS, "odd", odd)
    with pytest.raises(InvalidInput, match="disagree on the address of 'goal_position'"):
        sv.shared_register("goal_position")
