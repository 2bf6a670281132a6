"""Self-collision check cost per configuration: ``SelfCollision`` against pinocchio's
``computeDistances`` on the same shape pairs, side by side.

Configurations of Justina's right arm uniform within the limits, in batches.
Compared, per configuration:

* ``SelfCollision.distances(Q, cutoff=SELF_MARGIN)`` (what the motion check
  runs: exact below the margin, a lower bound above it);
* ``SelfCollision.distances(Q)`` (exact minimum for every configuration);
* the baseline: pinocchio's ``computeDistances`` over the same shape pairs, one
  configuration at a time (coal on every pair, no prefilter).

Also reported: how often the two exact minima agree (1e-6 m) and how often the
margin test agrees with the baseline's minimum.

    PYTHONPATH=src python benchmarks/selfcollision.py [--quick] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from optgrasp.collision.selfcollision import SELF_MARGIN, self_collision
from optgrasp.robot import load_robot


def baseline(sc):
    """pinocchio's GeometryModel with exactly ``sc``'s shape pairs, and a distance function."""
    model = sc.robot.full_model
    geom = pin.buildGeomFromUrdf(model, str(sc.robot.urdf), pin.COLLISION)
    for i, j in zip(sc._a, sc._b, strict=True):
        geom.addCollisionPair(pin.CollisionPair(geom.getGeometryId(sc.shapes[i].name),
                                                geom.getGeometryId(sc.shapes[j].name)))
    data, gdata = model.createData(), geom.createData()
    idx = [model.joints[model.getJointId(n)].idx_q for n in sc.robot.joint_names]

    def distances(Q):
        out = np.empty(len(Q))
        q_full = pin.neutral(model)
        for k, q in enumerate(Q):
            q_full[idx] = q
            pin.computeDistances(model, data, geom, gdata, q_full)
            out[k] = min(r.min_distance for r in gdata.distanceResults)
        return out

    return distances


def timed(f, Q, repeats: int) -> list[float]:
    """Per-configuration time (us) of ``f(Q)`` over ``repeats`` calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f(Q)
        out.append((time.perf_counter() - t0) / len(Q) * 1e6)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--batches", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="benchmarks/results/selfcollision.json")
    args = ap.parse_args()
    batches = 2 if args.quick else args.batches
    robot = load_robot()
    sc = self_collision(robot)
    ref = baseline(sc)
    rng = np.random.default_rng(args.seed)
    cost = {"SelfCollision, cutoff = SELF_MARGIN": [], "SelfCollision, exact": [],
            "pinocchio computeDistances (baseline)": []}
    agree_exact = agree_margin = total = 0
    for _ in range(batches):
        Q = robot.random_q(args.batch, rng)
        cost["SelfCollision, cutoff = SELF_MARGIN"] += timed(
            lambda Q: sc.distances(Q, cutoff=SELF_MARGIN), Q, 3)
        cost["SelfCollision, exact"] += timed(sc.distances, Q, 1)
        t0 = time.perf_counter()
        d_ref = ref(Q)
        cost["pinocchio computeDistances (baseline)"].append(
            (time.perf_counter() - t0) / len(Q) * 1e6)
        agree_exact += int(np.sum(np.abs(sc.distances(Q).distance - d_ref) <= 1e-6))
        agree_margin += int(np.sum(sc.clear(Q, SELF_MARGIN) == (d_ref >= SELF_MARGIN)))
        total += len(Q)
    print(f"{total} random right-arm configurations in batches of {args.batch}, "
          f"{len(sc.pairs)} shape pairs checked, margin {SELF_MARGIN * 1e3:.1f} mm")
    print(f"{'per configuration (us)':42s} {'median':>9s} {'p95':>9s}")
    stats = {}
    for k, v in cost.items():
        stats[k] = {"median_us": float(np.median(v)), "p95_us": float(np.percentile(v, 95)),
                    "n_batches": len(v)}
        print(f"{k:42s} {stats[k]['median_us']:9.1f} {stats[k]['p95_us']:9.1f}")
    print(f"exact minimum equal to the baseline's (1e-6 m): {agree_exact}/{total}; "
          f"margin test agrees: {agree_margin}/{total}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "selfcollision", "configurations": total, "batch": args.batch,
        "seed": args.seed, "pairs": len(sc.pairs), "margin_m": SELF_MARGIN,
        "per_configuration": stats, "exact_agree": agree_exact, "margin_agree": agree_margin,
        "machine": {"python": sys.version.split()[0], "platform": platform.platform()},
    }, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
