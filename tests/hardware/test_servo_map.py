from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from optgrasp.hardware.servo_map import (
    ServoMapError,
    default_servo_map_path,
    load_servo_map,
    parse_servo_map,
)


def test_justina_map(servo_map) -> None:
    assert servo_map.joint_names == tuple(f"right_arm_j{i}" for i in range(1, 8))
    assert len(servo_map.all_ids) == 10 and len(set(servo_map.all_ids)) == 10
    models = list(servo_map.models().values())
    assert (models.count("MX-106"), models.count("MX-64"), models.count("MX-28")) == (5, 2, 3)
    j1 = servo_map.joints[0]
    assert j1.slave is not None and j1.slave.model == "MX-106" and j1.model == "MX-106"
    assert [j.model for j in servo_map.joints] == ["MX-106", "MX-106", "MX-64", "MX-106",
                                                   "MX-106", "MX-64", "MX-28"]
    assert servo_map.gripper is not None and len(servo_map.gripper.servos) == 2
    assert servo_map.baudrate == 1_000_000 and servo_map.return_delay_us == 0
    assert servo_map.source == str(default_servo_map_path())


def raw() -> dict:
    with default_servo_map_path().open("rb") as fh:
        return tomllib.load(fh)


def edit(fn) -> dict:
    data = raw()
    fn(data)
    return data


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.pop("bus"), r"missing key servo map\.bus"),
        (lambda d: d.update(extra=1), r"unknown key servo map\.extra"),
        (lambda d: d["bus"].update(baud=1), r"unknown key bus\.baud"),
        (lambda d: d["bus"].update(baudrate="fast"), r"bus\.baudrate must be int, got 'fast'"),
        (lambda d: d["bus"].update(baudrate=0), r"bus\.baudrate must be positive"),
        (lambda d: d["bus"].update(return_delay_us=3), r"return_delay_us must be even"),
        (lambda d: d["joints"][2].pop("model"), r"missing key joints\[2\]\.model"),
        (lambda d: d["joints"][1].update(id=True), r"joints\[1\]\.id must be int, got True"),
        (lambda d: d["joints"][1].update(id=254), r"joints\[1\]\.id must be in 0\.\.253"),
        (lambda d: d["joints"][1].update(model="XM430"),
         r"joints\[1\]\.model 'XM430' is not one of"),
        (lambda d: d["joints"][1].update(direction=2), r"joints\[1\]\.direction must be 1 or -1"),
        (lambda d: d["joints"][1].update(zero_ticks=5000), r"zero_ticks must be in 0\.\.4095"),
        (lambda d: d["joints"][0]["slave"].update(reverse=1),
         r"joints\[0\]\.slave\.reverse must be bool"),
        (lambda d: d["joints"][0]["slave"].update(speed=1),
         r"unknown key joints\[0\]\.slave\.speed"),
        (lambda d: d["joints"][2].update(slave={"id": 40, "model": "MX-64", "reverse": False}),
         r"master/slave needs models with a drive mode"),
        (lambda d: d["joints"][3].update(id=1), r"servo ID\(s\) \[1\] appear more than once"),
        (lambda d: d["joints"][3].update(name="right_arm_j1"), r"joint names must be unique"),
        (lambda d: d.update(joints=[]), r"joints must list at least one joint"),
        (lambda d: d["gripper"].update(torque_limit=2.0),
         r"gripper\.torque_limit must be in \[0, 1\]"),
        (lambda d: d["gripper"].update(open_rad="wide"), r"gripper\.open_rad must be float or int"),
        (lambda d: d["gripper"]["servos"][0].pop("id"), r"missing key gripper\.servos\[0\]\.id"),
        (lambda d: d["joints"].__setitem__(0, 5), r"joints\[0\] must be a table"),
    ],
)
def test_validation_names_key_and_file(change, match: str) -> None:
    with pytest.raises(ServoMapError, match=match) as info:
        parse_servo_map(edit(change), "my_map.toml")
    assert str(info.value).startswith("my_map.toml: ")


def test_gripper_is_optional() -> None:
    smap = parse_servo_map(edit(lambda d: d.pop("gripper")))
    assert smap.gripper is None and len(smap.all_ids) == 8


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ServoMapError, match="does not exist"):
        load_servo_map(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[bus\nbaudrate = 1\n")
    with pytest.raises(ServoMapError, match="bad.toml: not valid TOML"):
        load_servo_map(bad)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text('[bus]\nbaudrate = 1000000\nreturn_delay_us = 0\n'
                     '[[joints]]\nname = "a"\nid = 1\n')
    with pytest.raises(ServoMapError, match=r"wrong\.toml: missing key joints\[0\]\.model"):
        load_servo_map(wrong)
