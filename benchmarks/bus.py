"""Control cycle and trajectory streaming on the simulated Dynamixel chain.

Control cycle = sync write of 8 goal positions + bulk read of position, speed
and load of 8 servos (Justina's 7 joints and the joint-1 slave), compared side
by side with ROBOTIS's dynamixel-sdk doing the same cycle on the same chain,
and with the wire-time bound at 1 Mbps. Then the demo's whole pick trajectory
is streamed with ArmDriver.execute at 100 and 200 Hz.

The chain runs in its own process (``optgrasp sim-bus``), as real servos sit
outside the client; ``--in-process`` runs it in a thread of this process.

    PYTHONPATH=src python benchmarks/bus.py [--quick] [--in-process] [--out PATH]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from optgrasp.errors import BusError
from optgrasp.hardware import protocol as p
from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servo_map import load_servo_map
from optgrasp.hardware.sim import SimulatedChain

BAUD = 1_000_000
BUDGET_S = 0.005


def pick_trajectory():
    """The demo's whole pick (ready -> pre-grasp -> grasp -> close -> lift -> retreat),
    planned by the pipeline from the rest posture, and the robot it is for."""
    from optgrasp.commands.demo import demo_scene
    from optgrasp.pipeline import pick
    from optgrasp.robot import load_robot

    robot = load_robot()
    report = pick(robot, demo_scene(0, robot).cloud)
    if report.trajectory is None or not report.trajectory.success:
        raise RuntimeError(f"the demo pick did not plan: {report.reason}")
    return robot, report.trajectory


def stats(samples: list[float], errors: int, retries: int) -> dict[str, float]:
    """Timing of the successful cycles; ``errors`` failed cycles, ``retries`` resent packets."""
    a = np.asarray(samples)
    return {"median_s": float(np.median(a)), "p95_s": float(np.percentile(a, 95)),
            "max_s": float(a.max()), "n": int(a.size), "errors": errors, "retries": retries}


def cycle_bytes(ids: list[int]) -> tuple[int, int]:
    tx = len(p.sync_write(30, 2, {i: b"\x00\x08" for i in ids}))
    tx += len(p.bulk_read([(i, 36, 6) for i in ids]))
    rx = len(ids) * (6 + 6)
    return tx, rx


def bench_optgrasp(port: str, ids: list[int], n: int) -> dict[str, float]:
    times, errors = [], 0
    with DynamixelBus(port, BAUD, latency_s=0.02) as bus:
        for k in range(n):
            goals = {i: (2048 + (k % 50)).to_bytes(2, "little") for i in ids}
            t0 = time.perf_counter()
            try:
                bus.sync_write(30, 2, goals)
                bus.bulk_read([(i, 36, 6) for i in ids])
            except BusError:
                errors += 1
                continue
            times.append(time.perf_counter() - t0)
        return stats(times, errors, bus.stats().retries)


def bench_sdk(port_name: str, ids: list[int], n: int) -> dict[str, float] | None:
    try:
        import dynamixel_sdk as sdk
    except ImportError:
        return None
    port = sdk.PortHandler(port_name)
    port.openPort()
    port.setBaudRate(BAUD)
    ph = sdk.PacketHandler(1.0)
    param = [x for i in ids for x in (6, i, 36)]
    times, errors = [], 0
    for k in range(n):
        t0 = time.perf_counter()
        group = sdk.GroupSyncWrite(port, ph, 30, 2)
        for i in ids:
            group.addParam(i, list((2048 + (k % 50)).to_bytes(2, "little")))
        group.txPacket()
        ph.bulkReadTx(port, param, len(param))
        results = [ph.readRx(port, i, 6)[1] for i in ids]
        if any(r != sdk.COMM_SUCCESS for r in results):
            errors += 1  # the SDK does not retry
            continue
        times.append(time.perf_counter() - t0)
    port.closePort()
    return stats(times, errors, 0)


@contextlib.contextmanager
def simulated_chain(wire_time: bool, in_process: bool) -> Iterator[str]:
    """Start Justina's simulated chain; yields its device path."""
    if in_process:
        with SimulatedChain(load_servo_map(), wire_time=wire_time) as chain:
            yield chain.port
        return
    cmd = [sys.executable, "-m", "optgrasp.cli", "sim-bus"] + (["--wire-time"] if wire_time else [])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=env)
    try:
        port = proc.stdout.readline().strip()
        if not port:
            raise RuntimeError("the simulated chain did not start")
        yield port
    finally:
        proc.send_signal(signal.SIGINT)  # clean shutdown of the chain
        proc.wait(timeout=10)


def zero_return_delay(port: str) -> None:
    """The servos' factory return delay is 500 us; the arm driver sets it to 0."""
    with DynamixelBus(port, BAUD, latency_s=0.02) as bus:
        bus.write(p.BROADCAST_ID, 5, [0])


def bench_stream(port: str, smap, robot, trajectory, rate: float) -> dict[str, float]:
    with DynamixelBus(port, BAUD, latency_s=0.02) as bus:
        arm = ArmDriver(bus, smap, robot.lower, robot.upper, robot.joint_names,
                        velocity_limit=robot.velocity_limit)
        arm.connect()
        rep = arm.execute(trajectory, rate_hz=rate)
        if not rep.ok:
            raise RuntimeError(f"streaming failed: {rep.error}")
        return {"rate_hz": rate, "samples": rep.n_samples, "achieved_rate_hz": rep.achieved_rate_hz,
                "deadline_misses": rep.deadline_misses, "max_lateness_s": rep.max_lateness_s,
                "cycle_median_s": rep.cycle_median_s, "cycle_p95_s": rep.cycle_p95_s,
                "following_error_max_rad": float(rep.following_error_max.max())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run")
    ap.add_argument("--in-process", action="store_true", help="run the chain in a thread")
    ap.add_argument("--out", default="benchmarks/results/bus.json")
    args = ap.parse_args(argv)
    n = 200 if args.quick else 2000
    robot, trajectory = pick_trajectory()
    smap = load_servo_map()
    ids = [j.id for j in smap.joints] + [j.slave.id for j in smap.joints if j.slave]
    tx, rx = cycle_bytes(ids)
    bound = (tx + rx) * 10 / BAUD
    rows: dict[str, dict] = {}
    for wire in (False, True):
        with simulated_chain(wire, args.in_process) as port:
            zero_return_delay(port)
            tag = "wire-time sim" if wire else "instant sim"
            rows[f"optgrasp DynamixelBus, {tag}"] = bench_optgrasp(port, ids, n)
            sdk_row = bench_sdk(port, ids, n)
            if sdk_row is not None:
                rows[f"dynamixel-sdk, {tag}"] = sdk_row
    streams = []
    for rate in (100.0, 200.0):  # a fresh chain each: the pick starts from the rest posture
        with simulated_chain(True, args.in_process) as port:
            streams.append(bench_stream(port, smap, robot, trajectory, rate))

    print(f"machine load average (1 min): {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    where = "a thread of this process" if args.in_process else "its own process"
    print(f"simulated chain in {where}")
    print(f"control cycle: sync write 8 goals + bulk read 8 x 6 bytes, {n} cycles, 1 Mbps")
    print(f"bytes per cycle: {tx} sent + {rx} received = {tx + rx}; "
          f"wire-time bound {bound * 1e3:.3f} ms")
    print(f"{'client':<42}{'median ms':>10}{'p95 ms':>10}{'x bound':>9}{'p95<=5ms':>9}"
          f"{'failed':>8}{'retries':>8}")
    for name, r in rows.items():
        ok = "yes" if r["p95_s"] <= BUDGET_S else "NO"
        print(f"{name:<42}{r['median_s'] * 1e3:>10.3f}{r['p95_s'] * 1e3:>10.3f}"
              f"{r['median_s'] / bound:>9.2f}{ok:>9}{r['errors']:>8}{r['retries']:>8}")
    print(f"\nstreaming the demo's whole pick ({trajectory.duration:.2f} s, "
          f"{len(trajectory.segments)} segments) with ArmDriver.execute (wire-time sim)")
    print(f"{'rate Hz':>8}{'samples':>9}{'achieved Hz':>13}{'misses':>8}{'max late ms':>13}"
          f"{'cycle med ms':>14}{'cycle p95 ms':>14}")
    for s in streams:
        print(f"{s['rate_hz']:>8.0f}{s['samples']:>9}{s['achieved_rate_hz']:>13.2f}"
              f"{s['deadline_misses']:>8}{s['max_lateness_s'] * 1e3:>13.3f}"
              f"{s['cycle_median_s'] * 1e3:>14.3f}{s['cycle_p95_s'] * 1e3:>14.3f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "bus", "quick": args.quick, "cycles": n, "baudrate": BAUD,
        "chain_in_process": args.in_process,
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "load_average_1min": os.getloadavg()[0]},
        "bytes_per_cycle": {"sent": tx, "received": rx}, "wire_time_bound_s": bound,
        "budget_s": BUDGET_S, "control_cycle": rows, "streaming": streams,
    }, indent=2) + "\n")
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
