"""The least-displacement formula of spec section 4 checked with Ruckig, against the study's printed
Eq. 15: for each case (speed, acceleration and jerk limit), the displacement simthrow uses, the one
Ruckig's time-optimal profile needs, and what a start at the Eq. 15 distance would really take
(docs/displacement.md)."""

from __future__ import annotations

import math

from simthrow.model.limits import displacement, study_eq15_displacement
from simthrow.trajectory._ruckig import VMAX_SLACK, end_position, lowest_position, position_motion, velocity_profile


def displacement_comparison(v: float, a: float, j: float) -> dict:
    """Spec displacement vs the study's Eq. 15 vs what Ruckig needs, for speed v [rad/s],
    acceleration limit a [rad/s^2] and jerk limit j [rad/s^3].

    Keys: ``knee`` (a^2/j, the speed from which the profile reaches the acceleration limit),
    ``spec`` (:func:`displacement`), ``eq15`` (:func:`study_eq15_displacement`), ``ruckig``
    (displacement of Ruckig's time-optimal profile from rest to (v, 0), velocity interface),
    ``t_opt`` (its duration), and for a start at distance eq15 before the release (position
    interface, target (0, v, 0)): ``eq15_room`` (how far below the release the planned motion
    reaches, i.e. the room it really needs), ``eq15_backwards`` (how far it first moves backwards
    past its start), ``eq15_duration``; these three are None when eq15 <= 0 (no start before the
    release exists) or Ruckig finds no trajectory.
    """
    v, a, j = float(v), float(a), float(j)
    vmax = v * (1.0 + VMAX_SLACK)
    tr, _ = velocity_profile(0.0, v, vmax, a, j, 0.0)
    ruck = end_position(tr)
    eq15 = float(study_eq15_displacement(v, a, j))
    row = {"v": v, "a": a, "j": j, "knee": a * a / j, "spec": float(displacement(v, a, j)),
           "eq15": eq15, "ruckig": ruck, "t_opt": float(tr.duration),
           "eq15_room": None, "eq15_backwards": None, "eq15_duration": None}
    if eq15 > 0.0:
        t2 = position_motion(-eq15, 0.0, v, vmax, a, j)
        if t2 is not None:
            lowest = lowest_position(t2)
            row.update(eq15_room=-lowest, eq15_backwards=max(0.0, -eq15 - lowest),
                       eq15_duration=float(t2.duration))
    return row


DISPLACEMENT_CASES = [(math.pi, 10.0, 100.0), (0.5, 10.0, 100.0), (math.pi, 10.0, 20.0), (0.5, 10.0, 20.0),
                      (math.pi, 1.0, 100.0), (0.5, 1.0, 100.0), (math.pi, 1.0, 20.0), (0.5, 1.0, 20.0)]


def displacement_table(cases=DISPLACEMENT_CASES) -> str:
    """Markdown table of :func:`displacement_comparison` over ``cases`` of (v, a, j)."""

    def f(x, nd=4):
        return "-" if x is None else f"{x:.{nd}f}"

    lines = ["| v | a | j | a^2/j | spec dq | Ruckig dq | abs(Ruckig - spec) | Eq. 15 dq | spec - Eq. 15 | "
             "room used from Eq. 15 start | "
             "backwards past start | T opt | T from Eq. 15 start |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v, a, j in cases:
        r = displacement_comparison(v, a, j)
        lines.append(f"| {f(v)} | {a:g} | {j:g} | {f(r['knee'])} | {f(r['spec'])} | {f(r['ruckig'])} | "
                     f"{abs(r['ruckig'] - r['spec']):.1e} | {f(r['eq15'])} | "
                     f"{f(r['spec'] - r['eq15'])} | {f(r['eq15_room'])} | {f(r['eq15_backwards'])} | "
                     f"{f(r['t_opt'])} | {f(r['eq15_duration'])} |")
    return "\n".join(lines)
