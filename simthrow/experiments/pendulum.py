"""The Eq. 11 and Eq. 12 objectives of a one-link pendulum throwing at constant full speed.

The pendulum: one hinge at height h = 0.1 m above the landing plane (the study arms' post), hinge
axis -y, a rigid link of length l = 1.0 m (the design studies' total reach) with the ball at its
tip. At q = 0 it hangs straight down; q > 0 swings the tip toward +x. It throws at its full speed
qdot = +pi rad/s (the study's speed limit), so the release state is a function of q alone:

    p = (l sin q, 0, h - l cos q),   v = l qdot (cos q, 0, sin q).

Where the ball never reaches z = 0 (``vz^2 + 2 g z0 < 0``: low in the swing, moving too slowly
upward), Eq. 11 is flat at 0 and Eq. 12 is the apex height (negative), which slopes toward valid
throws. The pendulum is built with ``mujoco.MjSpec`` and evaluated through the same problem code as
the arms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.flight import vacuum as ballistics
from simthrow.model.arm import Arm
from simthrow.optimize.solve import problem_for

PIVOT_HEIGHT = 0.1
"""Height [m] of the pendulum's hinge above the landing plane."""
LENGTH = 1.0
"""Hinge-to-ball length [m]."""
SPEED = math.pi
"""Constant joint speed [rad/s] of the throw."""


def pendulum_arm(length: float = LENGTH, height: float = PIVOT_HEIGHT, speed: float = SPEED) -> Arm:
    """The one-link pendulum as an :class:`Arm` (joint range +-pi, speed limit ``speed``)."""
    spec = mujoco.MjSpec()
    spec.modelname = "pendulum"
    spec.compiler.degree = False
    body = spec.worldbody.add_body(name="link", pos=[0, 0, height])
    body.add_joint(name="pivot_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0],
                   range=[-math.pi, math.pi])
    body.add_geom(name="link", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -length],
                  size=[0.02, 0, 0], mass=1.0)
    body.add_site(name="ball_site", pos=[0, 0, -length])
    spec.add_numeric(name="velocity_limit", data=[speed])
    return Arm.from_spec(spec, "ball_site", name="pendulum")


@dataclass(frozen=True)
class PendulumCurves:
    """Objectives over the joint angle: q [rad]; eq11, eq12 [m]; reaches: whether the throw lands;
    best_q [rad], best_distance [m]: the farthest throw on the grid."""

    length: float
    height: float
    speed: float
    q: tuple
    eq11: tuple
    eq12: tuple
    reaches: tuple
    best_q: float
    best_distance: float

    def to_dict(self) -> dict:
        return {"experiment": "pendulum", "length": self.length, "pivot_height": self.height,
                "speed": self.speed, "best_q": self.best_q, "best_distance": self.best_distance,
                "q": list(self.q), "eq11": list(self.eq11), "eq12": list(self.eq12),
                "reaches": list(self.reaches)}


def pendulum_curves(points: int = 361, length: float = LENGTH, height: float = PIVOT_HEIGHT,
                    speed: float = SPEED) -> PendulumCurves:
    """Eq. 11 and Eq. 12 over q in [-pi, pi] (``points`` samples) at qdot = +speed."""
    arm = pendulum_arm(length, height, speed)
    prob = problem_for(arm, "rsop")
    q = np.linspace(-math.pi, math.pi, points)
    x = np.stack([q, np.full_like(q, speed)], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f11 = prob.variant(objective="eq11").value(x)
        f12 = prob.variant(objective="eq12").value(x)
        p, v = arm.chain.release(x[:, :1], x[:, 1:])
        reaches = ballistics.reach_discriminant(p, v) >= 0
    k = int(np.argmax(f11))
    return PendulumCurves(length=length, height=height, speed=speed, q=tuple(q.tolist()),
                          eq11=tuple(f11.tolist()), eq12=tuple(f12.tolist()),
                          reaches=tuple(bool(r) for r in reaches), best_q=float(q[k]),
                          best_distance=float(f11[k]))
