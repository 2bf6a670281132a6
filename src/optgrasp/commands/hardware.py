"""``optgrasp sim-bus`` and ``optgrasp servo scan|read|torque``: the Dynamixel bus by hand."""

from __future__ import annotations

import argparse
import sys
import time

from rich.table import Table

from optgrasp.commands.render import console
from optgrasp.commands.types import positive_float, positive_int
from optgrasp.errors import BusTimeout, ServoError

MAX_ID = 253


def servo_ids(text: str) -> list[int]:
    """IDs from ``"1,2,5-8"`` (each 0-253)."""
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a servo ID or range: {part!r}") from None
        if not (0 <= a <= b <= MAX_ID):
            raise argparse.ArgumentTypeError(f"servo IDs must be 0-{MAX_ID}, got {part!r}")
        ids.extend(range(a, b + 1))
    return ids


def _open_bus(args: argparse.Namespace, retries: int = 2):
    from optgrasp.hardware.bus import DynamixelBus

    return DynamixelBus(args.port, args.baudrate, retries=retries)


def cmd_servo_scan(args: argparse.Namespace) -> int:
    """Ping every ID in range and list the servos that answer, with their model."""
    from optgrasp.hardware.servos import model_name

    con = console()
    found = []
    with _open_bus(args, retries=0) as bus:
        for sid in args.ids:
            try:
                bus.ping(sid)
            except BusTimeout:
                continue
            found.append((sid, model_name(bus.read_int(sid, 0, 2))))
    t = Table(title=f"{len(found)} servos on {args.port} at {args.baudrate} bps",
              title_justify="left")
    t.add_column("ID", justify="right")
    t.add_column("model")
    for sid, model in found:
        t.add_row(str(sid), model)
    con.print(t)
    return 0 if found else 1


def cmd_servo_read(args: argparse.Namespace) -> int:
    """Read position, speed, load, voltage, temperature and torque state of servos."""
    from optgrasp.hardware.servos import (
        CENTER_TICK,
        RAD_PER_TICK,
        load_to_fraction,
        model_name,
        speed_to_rad_s,
    )

    t = Table(title=f"servo state on {args.port}", title_justify="left")
    for col in ("ID", "model", "position [tick]", "angle from centre [deg]", "speed [rad/s]",
                "load [%]", "voltage [V]", "temperature [C]", "torque"):
        t.add_column(col, justify="right")
    missing: list[str] = []
    with _open_bus(args) as bus:
        for sid in args.ids:
            try:
                block = bus.read(sid, 36, 8)  # present position .. temperature
                number, torque = bus.read_int(sid, 0, 2), bus.read_int(sid, 24, 1)
            except (BusTimeout, ServoError) as exc:
                what = "no reply" if isinstance(exc, BusTimeout) else f"error {exc.flags:#04x}"
                t.add_row(str(sid), what, *["-"] * 7)
                missing.append(f"ID {sid}: {exc}")
                continue
            pos = int.from_bytes(block[0:2], "little")
            speed = int.from_bytes(block[2:4], "little")
            load = int.from_bytes(block[4:6], "little")
            t.add_row(str(sid), model_name(number), str(pos),
                      f"{(pos - CENTER_TICK) * RAD_PER_TICK * 57.29577951308232:+.2f}",
                      f"{float(speed_to_rad_s(speed)):+.3f}",
                      f"{100 * float(load_to_fraction(load)):+.1f}", f"{block[6] / 10:.1f}",
                      str(block[7]), "on" if torque else "off")
    console().print(t)
    for line in missing:
        print(f"optgrasp servo read: {line}", file=sys.stderr)
    return 1 if missing else 0


def cmd_servo_torque(args: argparse.Namespace) -> int:
    """Switch the torque of servos on or off."""
    value = 1 if args.state == "on" else 0
    with _open_bus(args) as bus:
        for sid in args.ids:
            bus.write_int(sid, 24, 1, value)
    console().print(f"torque switched {args.state} for IDs {', '.join(map(str, args.ids))}")
    return 0


def cmd_sim_bus(args: argparse.Namespace) -> int:
    """Start the simulated servo chain on a pseudo-terminal and print its device path, so
    that any Protocol 1.0 client can talk to it; runs until Ctrl-C or --duration."""
    from optgrasp.hardware.servo_map import load_servo_map
    from optgrasp.hardware.sim import SimulatedChain

    chain = SimulatedChain(load_servo_map(args.servo_map), baudrate=args.baudrate,
                           wire_time=args.wire_time)
    with chain:
        print(chain.port, flush=True)
        ids = ", ".join(str(s.id) for s in chain.servos)
        print(f"simulated Dynamixel chain (Protocol 1.0, {chain.baudrate} bps), IDs {ids}",
              file=sys.stderr, flush=True)
        try:
            time.sleep(args.duration) if args.duration is not None else _sleep_forever()
        except KeyboardInterrupt:
            pass
    return 0


def _sleep_forever() -> None:
    while True:
        time.sleep(1.0)


def _bus_arguments(p: argparse.ArgumentParser, ids_default: str | None) -> None:
    p.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    p.add_argument("--baudrate", type=positive_int, default=1_000_000,
                   help="bits per second (default 1,000,000)")
    if ids_default is None:
        p.add_argument("--ids", type=servo_ids, required=True, help="IDs, e.g. 1,2,5-8")
    else:
        p.add_argument("--ids", type=servo_ids, default=servo_ids(ids_default),
                       help=f"IDs, e.g. 1,2,5-8 (default {ids_default})")


def add_servo_arguments(p: argparse.ArgumentParser, parser_class) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=parser_class)
    sub.required = True
    scan = sub.add_parser("scan", help="list the servos that answer",
                          description=cmd_servo_scan.__doc__)
    _bus_arguments(scan, f"0-{MAX_ID}")
    scan.set_defaults(func=cmd_servo_scan)
    read = sub.add_parser("read", help="read the state of servos",
                          description=cmd_servo_read.__doc__)
    _bus_arguments(read, None)
    read.set_defaults(func=cmd_servo_read)
    torque = sub.add_parser("torque", help="switch torque on or off",
                            description=cmd_servo_torque.__doc__)
    torque.add_argument("state", choices=("on", "off"))
    _bus_arguments(torque, None)
    torque.set_defaults(func=cmd_servo_torque)


def add_sim_bus_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--servo-map", default=None, help="servo map TOML (default: Justina's)")
    p.add_argument("--baudrate", type=positive_int, default=None,
                   help="baud rate for wire-time emulation (default: the map's)")
    p.add_argument("--wire-time", action="store_true", help="delay replies by their wire time")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="stop after this many seconds (default: run until Ctrl-C)")
    p.set_defaults(func=cmd_sim_bus)

