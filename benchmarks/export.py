"""Speed of ``simthrow plan``: planning the farthest throw (KTOP optimisation and Ruckig) and
exporting it at a controller rate in each format.

    python benchmarks/export.py
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from simthrow.export.files import export_throw, write_export
from simthrow.model.arm import Arm
from simthrow.pipeline import plan

from _machine import load, stamp

CASES = (("ur5e", 500.0), ("ur5e", 125.0), ("panda", 1000.0), ("6r", 1000.0))


def main() -> int:
    before = load()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, rate in CASES:
            arm = Arm.builtin(name)
            plan(arm)  # warm-up (numba compilation)
            t0 = time.perf_counter()
            planned = plan(arm)
            sol, traj = planned.solution, planned.trajectory
            plan_s = time.perf_counter() - t0
            row = {"arm": name, "rate": rate, "plan_s": round(plan_s, 4)}
            for ext in (".json", ".csv", ".yaml", ".npz"):
                t0 = time.perf_counter()
                export = export_throw(arm.name, arm.joint_names, traj, rate, sol.landing, sol.limits, latency=0.068)
                write_export(export, Path(tmp) / f"t{ext}")
                row[f"export{ext}_ms"] = round((time.perf_counter() - t0) * 1e3, 2)
            row["samples"] = len(export.stream.time)
            results.append(row)
    print(json.dumps({"benchmark": "export", **stamp(before), "results": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
