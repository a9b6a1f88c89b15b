"""Kinematic design with throwing capacity (spec section 6): the RR and 6R design studies.

Every design point is an arm built by editing the shipped model with ``mujoco.MjSpec``: link geoms,
child body offsets and the end-effector site are scaled to the new lengths, and the edited spec is
compiled into an :class:`Arm` (the arm only: a throwing scene built from it,
:func:`simthrow.model.scene.build_scene`, puts the ball on the moved site). A zero-length link keeps
its joint: its capsule becomes a sphere of the same radius and mass at the
joint (MuJoCo rejects a capsule whose ``fromto`` points coincide).

The distance of a design is its KTOP optimum (Eq. 16) under the given speed and acceleration
limits, from the seeded multi-start solve (:func:`simthrow.optimize.solvers.solve`).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import minimize, minimize_scalar

from simthrow.io import jsonable
from simthrow.model.arm import BUILTIN_SITE, Arm
from simthrow.optimize.solve import problem_for
from simthrow.optimize.solvers import solve
from simthrow.parallel import batches, default_jobs, run_tasks

DESIGN_VELOCITY = math.pi
"""Joint speed limit [rad/s] of both design studies."""
DESIGN_ACCEL = 10.0
"""Joint acceleration limit [rad/s^2] of both design studies."""
STUDY_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Workspace weights A of the RR design objective (Eq. 22)."""
SIXR_MIN_LENGTH = 0.1
"""Shortest link group [m] of the 6R design."""

# Edits of the shipped models: (name of the element, kind, index of the link group it scales).
# RR groups: 0 = L1 (shoulder -> elbow), 1 = L2 (elbow -> ball).
_RR_EDITS = (("upper_arm", "geom", 0), ("forearm_link", "body", 0),
             ("forearm", "geom", 1), (BUILTIN_SITE, "site", 1))
# 6R groups: 0 = L2 (shoulder -> elbow), 1 = L34 (elbow -> joint 5), 2 = L56 (joint 5 -> ball).
_SIXR_EDITS = (("upper_arm", "geom", 0), ("forearm_link", "body", 0),
               ("forearm", "geom", 1), ("wrist_1_link", "body", 1), ("wrist_1", "geom", 1),
               ("wrist_2_link", "body", 1),
               ("wrist_2", "geom", 2), ("wrist_3_link", "body", 2), ("wrist_3", "geom", 2),
               (BUILTIN_SITE, "site", 2))
_SHIPPED_GROUPS = {"rr": (0.5, 0.6), "6r": (0.5, 0.4, 0.2)}


@functools.cache
def _base_spec(name: str) -> mujoco.MjSpec:
    return Arm.builtin(name).spec


def _scaled_arm(name: str, edits, lengths, label: str) -> Arm:
    base = _SHIPPED_GROUPS[name]
    spec = _base_spec(name).copy()
    scale = [length / b for length, b in zip(lengths, base)]
    for element, kind, group in edits:
        s = scale[group]
        if kind == "geom":
            geom = spec.geom(element)
            fromto = np.array(geom.fromto, dtype=float)
            tip = fromto[3:] * s
            if np.linalg.norm(tip - fromto[:3]) > 1e-9:
                geom.fromto = np.concatenate([fromto[:3], tip])
            else:
                geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
                geom.fromto = [math.nan] * 6
                geom.pos = fromto[:3]
        elif kind == "body":
            body = spec.body(element)
            body.pos = np.array(body.pos, dtype=float) * s
        else:
            site = spec.site(element)
            site.pos = np.array(site.pos, dtype=float) * s
    return Arm.from_spec(spec, BUILTIN_SITE, name=label)


def rr_arm(l1: float, total: float = 1.0) -> Arm:
    """The RR arm with shoulder->elbow ``l1`` and elbow->ball ``total - l1`` [m] (0 <= l1 <= total)."""
    if not (math.isfinite(l1) and math.isfinite(total) and total > 0 and -1e-12 <= l1 <= total + 1e-12):
        raise ValueError(f"need 0 <= L1 <= L with L > 0, got L1 = {l1}, L = {total}")
    l1 = min(max(l1, 0.0), total)
    return _scaled_arm("rr", _RR_EDITS, (l1, total - l1), f"rr_L1_{l1:.4f}")


def sixr_arm(l2: float, l34: float, l56: float) -> Arm:
    """The 6R arm with link groups L2 (shoulder->elbow), L34 (elbow->joint 5), L56 (joint 5->ball) [m].

    Within each group the shipped proportions are kept: forearm 3/4 and wrist_1 1/4 of L34; wrist_2
    1/2 and wrist_3 (to the ball) 1/2 of L56.
    """
    lengths = (l2, l34, l56)
    if not all(math.isfinite(v) and v >= 0 for v in lengths):
        raise ValueError(f"link lengths must be finite and >= 0, got {lengths}")
    return _scaled_arm("6r", _SIXR_EDITS, lengths, f"6r_{l2:.4f}_{l34:.4f}_{l56:.4f}")


def rr_workspace(l1, total: float = 1.0):
    """Eq. 21: workspace area ``pi (L^2 - (2 L1 - L)^2)`` [m^2] of a planar RR with reach L."""
    l1 = np.asarray(l1, dtype=float)
    return math.pi * (total ** 2 - (2.0 * l1 - total) ** 2)


def ktop_distance(arm: Arm, velocity: float = DESIGN_VELOCITY, accel: float = DESIGN_ACCEL,
                  seed: int = 0) -> float:
    """KTOP optimum [m] of an arm with one speed [rad/s] and acceleration [rad/s^2] limit on every joint."""
    prob = problem_for(arm, "ktop", accel=accel, velocity=velocity)
    with np.errstate(divide="ignore", invalid="ignore"):
        res = solve(prob, seed=seed)
        return float(prob.distance(res.x)[0])


def _rr_points(l1s, total, velocity, accel, seed) -> list:
    return [ktop_distance(rr_arm(l1, total), velocity, accel, seed) for l1 in l1s]


def _sixr_points(points, velocity, accel, seed) -> list:
    return [ktop_distance(sixr_arm(*p), velocity, accel, seed) for p in points]


# --- RR design ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class RrOptimum:
    """Optimal L1 [m] for one weight A; f: Eq. 22 objective there (normalised terms, see RrDesign);
    distance [m] and workspace [m^2] of that design."""

    A: float
    L1: float
    f: float
    distance: float
    workspace: float


@dataclass(frozen=True)
class RrDesign:
    """The RR design study: f(L1) = A Ws(L1)/Ws_max + (1 - A) Dc(L1)/Dc_max (Eq. 22).

    Ws (Eq. 21) is normalised by its maximum pi L^2 (at L1 = L/2) and Dc, the KTOP optimum, by its
    maximum over L1 (distance_max, the refined A = 0 optimum), so both terms lie in [0, 1].
    l1 [m], distance [m], workspace [m^2]: the grid; curves[A]: f on the grid; optima: refined per A.
    """

    total: float
    velocity: float
    accel: float
    seed: int
    l1: tuple
    distance: tuple
    workspace: tuple
    distance_max: float
    weights: tuple
    curves: dict
    optima: tuple
    wall_time_s: float

    def to_dict(self) -> dict:
        return {"experiment": "rr_design", "total_length": self.total, "velocity": self.velocity,
                "accel": self.accel, "seed": self.seed,
                "normalisation": "f = A Ws/(pi L^2) + (1 - A) Dc/Dc_max, Dc_max = max over L1 of the KTOP optimum",
                "distance_max": self.distance_max, "weights": list(self.weights),
                "grid": {"L1": list(self.l1), "distance": list(self.distance), "workspace": list(self.workspace),
                         "f": {str(a): list(v) for a, v in self.curves.items()}},
                "optima": [jsonable(o) for o in self.optima], "wall_time_s": self.wall_time_s}


def rr_design(weights=STUDY_WEIGHTS, *, points: int = 41, total: float = 1.0,
              velocity: float = DESIGN_VELOCITY, accel: float = DESIGN_ACCEL, seed: int = 0,
              jobs: int | None = None, backend: str = "loky", scheduler: str | None = None,
              progress: bool = False) -> RrDesign:
    """Curves f(L1) over ``points`` values of L1 in [0, L] and the refined optimal L1 per weight A."""
    weights = tuple(float(a) for a in weights)
    if not weights or not all(0.0 <= a <= 1.0 for a in weights):
        raise ValueError(f"weights A must lie in [0, 1], got {list(weights)}")
    if points < 3:
        raise ValueError(f"points must be >= 3, got {points}")
    jobs = jobs or default_jobs()
    t0 = time.perf_counter()
    grid = np.linspace(0.0, total, points)
    tasks = [(chunk, total, velocity, accel, seed) for chunk in batches(list(grid), max(1, points // (4 * jobs)))]
    parts = run_tasks(_rr_points, tasks, jobs=jobs, backend=backend, scheduler=scheduler,
                      progress=progress, desc="RR design", total=points)
    dist = np.array([d for part in parts for d in part])
    ws = rr_workspace(grid, total)

    cache = {}

    def dc(l1):
        l1 = float(min(max(l1, 0.0), total))
        if l1 not in cache:
            cache[l1] = ktop_distance(rr_arm(l1, total), velocity, accel, seed)
        return cache[l1]

    def refine(score, lo, hi):
        res = minimize_scalar(lambda l1: -score(l1), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4})
        return float(res.x)

    def bracket(values):
        i = int(np.argmax(values))
        return grid[max(i - 1, 0)], grid[min(i + 1, points - 1)], grid[i]

    lo, hi, g_best = bracket(dist)
    l1_max = refine(dc, lo, hi)
    best_l1 = l1_max if dc(l1_max) >= dist.max() else float(g_best)
    dc_max = max(dc(best_l1), float(dist.max()))
    ws_max = math.pi * total ** 2

    def f(A, l1, d):
        return A * rr_workspace(l1, total) / ws_max + (1.0 - A) * d / dc_max

    curves, optima = {}, []
    for A in weights:
        values = f(A, grid, dist)
        curves[A] = tuple(float(v) for v in values)
        lo, hi, g_best = bracket(values)
        l1 = refine(lambda x: f(A, x, dc(x)), lo, hi)  # noqa: B023  (called within this iteration)
        if f(A, l1, dc(l1)) < values.max():  # the grid point is better: keep it
            l1 = float(g_best)
        optima.append(RrOptimum(A=A, L1=l1, f=float(f(A, l1, dc(l1))), distance=dc(l1),
                                workspace=float(rr_workspace(l1, total))))
    return RrDesign(total=total, velocity=velocity, accel=accel, seed=seed, l1=tuple(grid.tolist()),
                    distance=tuple(dist.tolist()), workspace=tuple(ws.tolist()), distance_max=dc_max,
                    weights=weights, curves=curves, optima=tuple(optima),
                    wall_time_s=time.perf_counter() - t0)


# --- 6R design ---------------------------------------------------------------------------------
def sixr_feasible(l34, l56, total: float = 1.0, minimum: float = SIXR_MIN_LENGTH, tol: float = 1e-9):
    """Whether (L2 = total - L34 - L56, L34, L56) is a 6R design: each >= minimum and none longer
    than the sum of the other two (each <= total / 2)."""
    l34 = np.asarray(l34, dtype=float)
    l56 = np.asarray(l56, dtype=float)
    l2 = total - l34 - l56
    lengths = np.stack([l2, l34, l56])
    return np.all((lengths >= minimum - tol) & (lengths <= total / 2 + tol), axis=0)


@dataclass(frozen=True)
class SixrOptimum:
    """A 6R design [m] and its KTOP distance [m]."""

    L2: float
    L34: float
    L56: float
    distance: float


@dataclass(frozen=True)
class SixrDesign:
    """The 6R design study over (L34, L56), L2 = total - L34 - L56.

    l34, l56 [m]: grid axes; distance[i][j] [m] at (l34[j], l56[i]), None outside the constraints;
    optimum: found by SLSQP on (L34, L56) from L = total/3 each; grid_best: the best grid point;
    start: the start design; evaluations: KTOP solves the optimiser used.
    """

    total: float
    velocity: float
    accel: float
    seed: int
    minimum: float
    l34: tuple
    l56: tuple
    distance: tuple
    start: SixrOptimum
    optimum: SixrOptimum
    grid_best: SixrOptimum
    evaluations: int
    wall_time_s: float

    def to_dict(self) -> dict:
        return {"experiment": "6r_design", "total_length": self.total, "velocity": self.velocity,
                "accel": self.accel, "seed": self.seed, "minimum_length": self.minimum,
                "constraints": "L2 + L34 + L56 = L; each >= minimum; each <= L/2 (triangle inequality)",
                "grid": {"L34": list(self.l34), "L56": list(self.l56),
                         "distance": [list(r) for r in self.distance]},
                "start": jsonable(self.start), "optimum": jsonable(self.optimum),
                "grid_best": jsonable(self.grid_best), "evaluations": self.evaluations,
                "wall_time_s": self.wall_time_s}


def sixr_design(*, step: float = 0.025, total: float = 1.0, minimum: float = SIXR_MIN_LENGTH,
                velocity: float = DESIGN_VELOCITY, accel: float = DESIGN_ACCEL, seed: int = 0,
                jobs: int | None = None, backend: str = "loky", scheduler: str | None = None,
                progress: bool = False) -> SixrDesign:
    """Distance over a (L34, L56) grid of spacing ``step`` [m] within the constraints, and the optimum."""
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"step must be positive, got {step}")
    if not (0 < minimum <= total / 3):
        raise ValueError(f"minimum length must lie in (0, L/3], got {minimum}")
    jobs = jobs or default_jobs()
    t0 = time.perf_counter()
    count = int(round((total / 2 - minimum) / step)) + 1
    axis = np.linspace(minimum, total / 2, count)
    pts = [(i, j) for i in range(count) for j in range(count) if sixr_feasible(axis[j], axis[i], total, minimum)]
    designs = [(total - axis[j] - axis[i], axis[j], axis[i]) for i, j in pts]
    size = max(1, math.ceil(len(designs) / (8 * jobs)))
    tasks = [(chunk, velocity, accel, seed) for chunk in batches(designs, size)]
    parts = run_tasks(_sixr_points, tasks, jobs=jobs, backend=backend, scheduler=scheduler,
                      progress=progress, desc="6R design", total=len(designs))
    values = [d for part in parts for d in part]
    grid = [[None] * count for _ in range(count)]
    for (i, j), d in zip(pts, values):
        grid[i][j] = d
    k = int(np.argmax(values))
    l2, l34, l56 = map(float, designs[k])
    grid_best = SixrOptimum(l2, l34, l56, distance=float(values[k]))

    cache = {}

    def dist(x):
        key = (round(float(x[0]), 12), round(float(x[1]), 12))
        if key not in cache:
            l34, l56 = key
            cache[key] = ktop_distance(sixr_arm(total - l34 - l56, l34, l56), velocity, accel, seed)
        return cache[key]

    third = total / 3
    start = SixrOptimum(third, third, third, dist((third, third)))
    cons = [{"type": "ineq", "fun": lambda x: total - x[0] - x[1] - minimum},   # L2 >= minimum
            {"type": "ineq", "fun": lambda x: x[0] + x[1] - total / 2}]         # L2 <= L/2
    res = minimize(lambda x: -dist(x), np.array([third, third]), method="SLSQP",
                   bounds=[(minimum, total / 2)] * 2, constraints=cons,
                   options={"ftol": 1e-9, "eps": 1e-5, "maxiter": 100})
    x = np.clip(res.x, minimum, total / 2)
    optimum = SixrOptimum(float(total - x[0] - x[1]), float(x[0]), float(x[1]), dist(x))
    return SixrDesign(total=total, velocity=velocity, accel=accel, seed=seed, minimum=minimum,
                      l34=tuple(axis.tolist()), l56=tuple(axis.tolist()), distance=tuple(tuple(r) for r in grid),
                      start=start, optimum=optimum, grid_best=grid_best, evaluations=len(cache),
                      wall_time_s=time.perf_counter() - t0)
