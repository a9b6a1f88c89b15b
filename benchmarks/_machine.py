"""What every benchmark prints beside its numbers: the machine and its load before and after the run.

A timing means little without the machine it was taken on and what else was running: the load
averages (``os.getloadavg()``: runnable processes averaged over 1, 5 and 15 minutes) taken before
and after the run show whether the cores were shared. README speed numbers come from one run
whose load was low (well below the CPU count) both before and after.

    from _machine import load, with_machine       # benchmarks/ is the script's folder

    before = load()
    ...
    print(json.dumps(with_machine("name", results, before), indent=2))
"""

from __future__ import annotations

import os
import platform
import sys


def load() -> list[float]:
    """The 1, 5 and 15 minute load averages, rounded to 0.01."""
    return [round(x, 2) for x in os.getloadavg()]


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def machine() -> dict:
    """The machine a benchmark ran on: platform, CPU model and count, Python and library versions."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    versions = {}
    for name in ("numpy", "scipy", "numba", "mujoco", "ruckig"):
        module = sys.modules.get(name)
        if module is not None:
            versions[name] = getattr(module, "__version__", None)
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu": _cpu_model(),
            "cpu_count": os.cpu_count(), "usable_cpus": usable, "python": platform.python_version(), **versions}


def with_machine(benchmark: str, results, load_before: list[float], **settings) -> dict:
    """One JSON object: the benchmark's name, its settings, the machine, the load before and after
    (now), and the results as the benchmark measured them."""
    return {"benchmark": benchmark, **settings, "machine": machine(), "load_before": load_before,
            "load_after": load(), "results": results}


def stamp(load_before) -> dict:
    """The machine and the load before (as given, from :func:`load` or ``os.getloadavg()``) and
    after (now), to merge into a benchmark's own JSON object."""
    return {"machine": machine(), "load_before": [round(float(x), 2) for x in load_before],
            "load_after": load()}


def load_line(report: dict) -> str:
    """One line for the text output: CPUs and the load before and after."""
    m = report["machine"]
    return (f"{m['cpu_count']} CPUs ({m['cpu']}), {m['platform']}; load average before "
            f"{' '.join(f'{x:.2f}' for x in report['load_before'])}, after "
            f"{' '.join(f'{x:.2f}' for x in report['load_after'])}")
