"""Benchmark: the whole RSOP table of the study, Opt1..Opt11 on the RR, RRR and 6R arms.

    python benchmarks/experiments.py [--trials N] [--jobs K] [--seed S] [--json]

With the default 1000 trials that is 33,000 optimisations (3 arms x 11 procedures x 1000 trials),
run in parallel with joblib (loky, one worker per CPU by default). Reported per arm: the wall time of
its table, the mean time per optimisation measured inside the workers (guess generation included),
and the mean Opt9 time; then the total wall time. For scale, the study's MATLAB run took about
27 / 43 / 137 ms per Opt9 optimisation for the RR / RRR / 6R.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from simthrow.experiments.rsop import rsop_table
from simthrow.model.arm import Arm
from simthrow.parallel import default_jobs

from _machine import load, load_line, with_machine

ARMS = ("rr", "rrr", "6r")
STUDY_OPT9_MS = {"rr": 27.0, "rrr": 43.0, "6r": 137.0}


def main(argv=None) -> int:
    before = load()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000, help="trials per procedure (default 1000)")
    ap.add_argument("--jobs", type=int, default=default_jobs(), help="worker processes (default: all CPUs)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.trials < 1 or args.jobs < 1:
        print("experiments.py: error: --trials and --jobs must be >= 1", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = []
    for name in ARMS:
        table = rsop_table(Arm.builtin(name), trials=args.trials, seed=args.seed, jobs=args.jobs,
                           progress=sys.stderr.isatty())
        n_opt = sum(r.trials for r in table.rows)
        rows.append({"arm": name, "optimisations": n_opt, "wall_s": table.wall_time_s,
                     "mean_ms_per_optimisation": sum(r.time_ms * r.trials for r in table.rows) / n_opt,
                     "opt9_mean_ms": table.row("opt9").time_ms, "opt9_median_ms": table.row("opt9").time_ms_median,
                     "study_opt9_ms": STUDY_OPT9_MS[name]})
    total = time.perf_counter() - t0
    result = {"trials": args.trials, "jobs": args.jobs, "total_optimisations": sum(r["optimisations"] for r in rows),
              "total_wall_s": total, "arms": rows}
    report = with_machine("experiments", result, before)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{'arm':5} {'optimisations':>13} {'wall s':>7} {'ms/opt':>7} {'Opt9 ms':>8} {'study Opt9 ms':>13}")
    for r in rows:
        print(f"{r['arm']:5} {r['optimisations']:13d} {r['wall_s']:7.1f} {r['mean_ms_per_optimisation']:7.2f} "
              f"{r['opt9_mean_ms']:8.2f} {r['study_opt9_ms']:13.0f}")
    print(f"total {result['total_optimisations']} optimisations in {total:.1f} s with {args.jobs} workers "
          "(worker start-up included)")
    print(load_line(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
