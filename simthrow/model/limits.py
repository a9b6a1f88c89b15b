"""Joint limits and the least displacement a joint needs to reach a release speed from rest.

Spec section 4: for each joint, the least displacement needed to reach release speed |qdot| from rest
(and, symmetrically, to stop from it) under an acceleration limit ``a`` [rad/s^2] and optionally a jerk
limit ``j`` [rad/s^3], acceleration back to zero at release.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from simthrow.errors import LimitError


def _positive_vector(name: str, value, n: int, *, allow_none: bool = False) -> np.ndarray | None:
    """Broadcast ``value`` (scalar or length-n sequence) to a float array of shape (n,), all > 0."""
    if value is None:
        if allow_none:
            return None
        raise LimitError(f"{name} limit is missing")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise LimitError(f"{name} limit must be numeric, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise LimitError(f"{name} limit needs 1 or {n} values, got {arr.size}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise LimitError(f"{name} limit must be finite and positive, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class Limits:
    """Per-joint limits of an arm, all arrays of shape (n,).

    q_min, q_max: position bounds [rad]; qdot_max: speed bound [rad/s];
    accel: acceleration bound [rad/s^2] or None (RSOP, no trajectory);
    jerk: jerk bound [rad/s^3] or None (acceleration-limited profile only).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray
    accel: np.ndarray | None = None
    jerk: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.q_min)
        q_min = np.asarray(self.q_min, dtype=float).reshape(-1)
        q_max = np.asarray(self.q_max, dtype=float).reshape(-1)
        if q_max.shape != (n,):
            raise LimitError(f"position limits need {n} lower and {n} upper values")
        if not (np.all(np.isfinite(q_min)) and np.all(np.isfinite(q_max))):
            raise LimitError("position limits must be finite (give every chain joint a range)")
        if np.any(q_max <= q_min):
            raise LimitError(f"position limits must have q_min < q_max, got {q_min.tolist()} / {q_max.tolist()}")
        object.__setattr__(self, "q_min", q_min)
        object.__setattr__(self, "q_max", q_max)
        object.__setattr__(self, "qdot_max", _positive_vector("velocity", self.qdot_max, n))
        object.__setattr__(self, "accel", _positive_vector("acceleration", self.accel, n, allow_none=True))
        object.__setattr__(self, "jerk", _positive_vector("jerk", self.jerk, n, allow_none=True))
        if self.jerk is not None and self.accel is None:
            raise LimitError("a jerk limit needs an acceleration limit too")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.q_min)

    def with_(self, **changes) -> "Limits":
        """A copy with some fields replaced (scalars broadcast to every joint)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        def lst(a):
            return None if a is None else [float(x) for x in a]

        return {"q_min": lst(self.q_min), "q_max": lst(self.q_max), "qdot_max": lst(self.qdot_max),
                "accel": lst(self.accel), "jerk": lst(self.jerk)}


def displacement(qdot, accel, jerk=None):
    """Least displacement [rad] to reach speed |qdot| [rad/s] from rest (spec section 4).

    accel [rad/s^2] and jerk [rad/s^3] broadcast against qdot. With jerk None: qdot^2 / (2 a) (Eq. 14).
    With jerk: qdot^2/(2a) + |qdot| a/(2j) when |qdot| >= a^2/j, else |qdot| sqrt(|qdot|/j), the
    displacement of the time-optimal jerk-limited profile from rest ending at zero acceleration.
    """
    return displacement_and_derivative(qdot, accel, jerk)[0]


def displacement_and_derivative(qdot, accel, jerk=None):
    """(dq, d dq / d qdot), elementwise; the derivative is continuous (the formula is C1)."""
    qdot = np.asarray(qdot, dtype=float)
    a = np.asarray(accel, dtype=float)
    s = np.abs(qdot)
    sign = np.sign(qdot)
    if jerk is None:
        return qdot * qdot / (2.0 * a), qdot / a
    j = np.asarray(jerk, dtype=float)
    full = s >= a * a / j  # the profile reaches the acceleration limit
    dq_full = s * s / (2.0 * a) + s * a / (2.0 * j)
    d_full = sign * (s / a + a / (2.0 * j))
    root = np.sqrt(s / j)
    dq_short = s * root
    d_short = sign * 1.5 * root
    return np.where(full, dq_full, dq_short), np.where(full, d_full, d_short)


def study_eq15_displacement(qdot, accel, jerk):
    """The displacement as printed in the source study (Eq. 15), kept to show that it is not what a
    jerk-limited trajectory needs: (|qdot| - a^2/j)^2 / (2a) + (a / (2j)) (|qdot| - a^2/j)."""
    s = np.abs(np.asarray(qdot, dtype=float))
    a = np.asarray(accel, dtype=float)
    j = np.asarray(jerk, dtype=float)
    r = s - a * a / j
    return r * r / (2.0 * a) + a / (2.0 * j) * r


def max_speed_for_displacement(room, accel, jerk=None):
    """Inverse of :func:`displacement` in |qdot|: the largest speed reachable from rest within
    ``room`` [rad] (elementwise, room >= 0)."""
    room = np.maximum(np.asarray(room, dtype=float), 0.0)
    a = np.asarray(accel, dtype=float)
    if jerk is None:
        return np.sqrt(2.0 * a * room)
    j = np.asarray(jerk, dtype=float)
    knee = a * a / j  # speed at which the profile first reaches the acceleration limit
    knee_dq = knee * np.sqrt(knee / j)
    # short branch: room = s^1.5 / sqrt(j)  ->  s = (room sqrt(j))^(2/3)
    s_short = np.cbrt((room * np.sqrt(j)) ** 2)
    # full branch: s^2/(2a) + s a/(2j) - room = 0
    b = a / (2.0 * j)
    s_full = a * (-b + np.sqrt(b * b + 2.0 * room / a))
    return np.where(room >= knee_dq, s_full, s_short)
