"""Speed of aiming (simthrow.optimize.aim): solve time per target for each criterion, and targets per
second of a batch (aim, plan and simulate: simthrow.pipeline.aim.aim_targets).

Targets are drawn uniformly (seeded) over the annulus between 10 % and 90 % of the arm's greatest
reach. The Aimer (random population and its landings) is built once per arm and warmed up on one
target first (numba compilation is not measured); the time of its construction is reported apart.
Target for the 6R: at most 50 ms per target with the default criterion.

    python benchmarks/aim.py                     # 6r, 40 targets, batch of 40 on 1 and 2 jobs
    python benchmarks/aim.py --arm rrr --targets 20 --no-batch
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from simthrow.model.arm import Arm
from simthrow.model.limits import LimitOverrides
from simthrow.optimize.aim import AimCriterion
from simthrow.optimize.solve import optimize
from simthrow.pipeline.aim import aim_targets, aimer_for, choose
from simthrow.pipeline.config import ThrowConfig

from _machine import load, stamp


def targets_for(arm: Arm, count: int, seed: int) -> np.ndarray:
    reach = optimize(arm, "ktop", accel=10.0, jerk=100.0).distance
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(0.1 ** 2, 0.9 ** 2, count)) * reach
    phi = rng.uniform(-np.pi, np.pi, count)
    if arm.planar:
        return np.stack([r * np.sign(phi), np.zeros(count)], axis=1)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def stats(times, cpu) -> dict:
    """Wall-clock and CPU time per target [ms]. The CPU time of this process is what the solve costs
    on an idle core; the wall time also contains waiting for other users' processes."""
    t = np.asarray(times) * 1e3
    c = np.asarray(cpu) * 1e3
    return {"median_ms": float(np.median(t)), "mean_ms": float(t.mean()), "p90_ms": float(np.percentile(t, 90)),
            "max_ms": float(t.max()), "cpu_median_ms": float(np.median(c)), "cpu_mean_ms": float(c.mean())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", default="6r")
    ap.add_argument("--targets", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-batch", action="store_true", help="skip the batch (simulation) measurement")
    args = ap.parse_args()

    arm = Arm.builtin(args.arm)
    targets = targets_for(arm, args.targets, args.seed)
    load_before = load()
    t0 = time.perf_counter()
    aimer = aimer_for(arm, ThrowConfig(limits=LimitOverrides(accel=10.0, jerk=100.0)))
    build = time.perf_counter() - t0
    choose(aimer, targets[0], robust=True)  # warm-up
    out = {"benchmark": "aim", "arm": arm.name, "targets": len(targets), "accel": 10.0, "jerk": 100.0,
           "aimer_build_ms": build * 1e3}
    for criterion in AimCriterion:
        times, cpu, misses, hits = [], [], [], 0
        for t in targets:
            start, cstart = time.perf_counter(), time.process_time()
            res = aimer.aim(t, criterion, reach_on_miss=False)
            times.append(time.perf_counter() - start)
            cpu.append(time.process_time() - cstart)
            misses.append(res.miss)
            hits += 1
        out[criterion.value] = {**stats(times, cpu), "hits": hits, "largest_predicted_miss_m": float(max(misses))}
    rob, rob_cpu = [], []
    for t in targets:
        start, cstart = time.perf_counter(), time.process_time()
        choose(aimer, t, robust=True)
        rob.append(time.perf_counter() - start)
        rob_cpu.append(time.process_time() - cstart)
    out["robust_both_criteria"] = stats(rob, rob_cpu)
    if not args.no_batch:
        batch = {}
        for jobs in (1, 2):
            table = aim_targets(arm, targets, ThrowConfig(limits=LimitOverrides(accel=10.0, jerk=100.0)), jobs=jobs)
            batch[f"jobs_{jobs}"] = {"targets_per_second": table.targets_per_second, "wall_s": table.wall_time,
                                     "hits": sum(r.hit for r in table.rows),
                                     "largest_miss_mm": max(r.miss for r in table.rows if r.hit) * 1e3}
        out["batch_aim_plan_simulate"] = batch
    out.update(stamp(load_before))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
