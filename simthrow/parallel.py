"""Running independent trials in parallel with joblib, reproducibly.

Every trial draws its random numbers from its own generator, ``default_rng([seed, stream, trial])``,
so a trial's result depends only on the seed, the stream (which experiment row it belongs to) and its
index: never on how trials are grouped into tasks, on the number of workers, or on the backend.
Trials are grouped into batches (one joblib task per batch) to keep the per-task overhead small.

Backends: ``"loky"`` (processes on this machine, the default), ``"sequential"`` (in this process),
``"dask"`` (a Dask cluster: give the scheduler address, or have a ``distributed.Client`` open in this
process) and any other backend registered with joblib (for example ``"ray"`` after
``ray.util.joblib.register_ray()``).

Bit-for-bit equal results also need the same BLAS threading in every worker: scipy's SLSQP rounds
differently when OpenBLAS runs more than one thread. The loky workers are started with one BLAS
thread each (also for ``jobs=1``, which runs in one worker process); Dask's nanny starts its workers
with ``OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=1`` by default. The ``"sequential"`` backend computes in
the calling process and matches the others only if that process's BLAS runs one thread (start it
with ``OPENBLAS_NUM_THREADS=1``).
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterable, Sequence

import joblib
import numpy as np
from joblib.executor import get_memmapping_executor
from tqdm.auto import tqdm

from simthrow.errors import SimthrowError

BACKENDS = ("loky", "sequential", "dask")
"""Backends the CLI offers; the library passes any joblib backend name through."""


def trial_rng(seed: int, stream: int, trial: int) -> np.random.Generator:
    """The random generator of one trial: a function of (seed, stream, trial) only."""
    return np.random.default_rng([int(seed), int(stream), int(trial)])


def default_jobs() -> int:
    """Number of worker processes used when none is given: the machine's CPU count."""
    return max(1, os.cpu_count() or 1)


def batches(items: Sequence, size: int) -> list:
    """``items`` cut into consecutive lists of at most ``size`` (>= 1) elements."""
    size = max(1, int(size))
    return [list(items[i:i + size]) for i in range(0, len(items), size)]


def batch_size(total: int, jobs: int, *, per_worker: int = 8, largest: int = 100) -> int:
    """A batch size giving each worker about ``per_worker`` tasks (at most ``largest`` trials each)."""
    return max(1, min(largest, math.ceil(total / (max(1, jobs) * per_worker))))


@contextlib.contextmanager
def backend_context(backend: str = "loky", scheduler: str | None = None):
    """Make ``backend`` joblib's active backend; for "dask", connect to ``scheduler`` first.

    For "dask" without a scheduler address, a ``distributed.Client`` already open in this process is
    used. Yields the number of jobs the backend should be given (None: the caller's choice).
    """
    if backend != "dask":
        if scheduler is not None:
            raise SimthrowError(f"a scheduler address only goes with the dask backend, not {backend!r}")
        yield None
        return
    try:
        import distributed
    except ImportError:
        raise SimthrowError("the dask backend needs dask.distributed: pip install 'dask[distributed]'") from None
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SimthrowError(f"cannot reach the dask scheduler at {scheduler!r}: "
                                f"{' '.join(str(exc).split())}") from None
        try:
            with joblib.parallel_config(backend="dask"):
                yield -1
        finally:
            client.close()
        return
    try:
        distributed.get_client()
    except ValueError:
        raise SimthrowError("the dask backend needs a scheduler address (--scheduler tcp://HOST:8786) "
                            "or an open distributed.Client") from None
    with joblib.parallel_config(backend="dask"):
        yield -1


def run_tasks(fn: Callable, tasks: Iterable[tuple], *, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, progress: bool = False, desc: str | None = None,
              total: int | None = None, units: Callable | None = len) -> list:
    """``[fn(*task) for task in tasks]``, run by joblib on ``jobs`` workers, in task order.

    fn must be a module-level function (it is pickled to the workers). progress: show a tqdm bar
    on stderr that advances by ``units(result)`` per finished task (default: the length of the
    result, i.e. trials per batch) up to ``total``.
    """
    tasks = list(tasks)
    if not tasks:
        return []
    if jobs < 1:
        raise SimthrowError(f"jobs must be >= 1, got {jobs}")
    bar = tqdm(total=total if total is not None else len(tasks), desc=desc, disable=not progress,
               unit="opt" if units is not None else "task", leave=False, dynamic_ncols=True)
    out = []
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        backend_jobs = stack.enter_context(backend_context(backend, scheduler))
        if backend == "sequential":
            results = (fn(*t) for t in tasks)
        elif backend == "loky" and jobs == 1:
            # joblib runs n_jobs=1 in this process; use one loky worker instead, so that its BLAS
            # threading (and so every result) is that of the parallel runs.
            executor = get_memmapping_executor(1, env=_ONE_THREAD)
            results = (f.result() for f in [executor.submit(fn, *t) for t in tasks])
        else:
            if backend == "loky":
                stack.enter_context(joblib.parallel_config(backend="loky", inner_max_num_threads=1))
                kw = {}
            else:
                kw = {} if backend == "dask" else {"backend": backend}
            parallel = joblib.Parallel(n_jobs=backend_jobs or jobs, return_as="generator", batch_size=1, **kw)
            results = parallel(joblib.delayed(fn)(*t) for t in tasks)
        for r in results:
            out.append(r)
            bar.update(units(r) if units is not None else 1)
    return out


# The environment joblib's loky backend gives its workers with inner_max_num_threads=1, so that the
# one-worker executor and the parallel runs can share (reuse) the same worker processes.
_ONE_THREAD = {var: "1" for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMBA_NUM_THREADS",
                                    "NUMEXPR_NUM_THREADS", "ENABLE_IPC")}
