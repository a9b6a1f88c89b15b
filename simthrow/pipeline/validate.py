"""Validation of a throw in MuJoCo (spec sections 4-5): optimise the KTOP release state, plan the
Ruckig trajectory through it, check it against every limit, execute it in the simulator, and compare
where the ball really lands with the analytic landing point of the planned release state.

The landing error is split into three parts whose vectors add up to it exactly:

    simulated - planned = (simulated - ballistic(ball at release))        flight
                        + (ballistic(ball) - ballistic(site at release))   ball versus site (grip)
                        + (ballistic(site) - planned)                      arm tracking

where ballistic(x) is the analytic landing point (Eq. 6, 7) of a release state x, "ball" is the
ball centre's simulated state at the release instant and "site" the end-effector site's, computed
from the simulated joint positions and speeds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from simthrow.flight import vacuum as ballistics
from simthrow.model.arm import Arm
from simthrow.simulate.dynamics import TorqueReport, rollout_torques
from simthrow.errors import InfeasibleError, ModelError, SimulationError
from simthrow.optimize.solve import optimize
from simthrow.optimize.solution import ThrowSolution
from simthrow.io import jsonable
from simthrow.model.scene import BALL_BODY, GRIP, find_ball, with_ball
from simthrow.simulate.rollout import Gains, Rollout, prepare_model, simulate
from simthrow.trajectory.throw import LimitMargins, ThrowTrajectory, plan_throw

DEFAULT_ACCEL = 10.0
"""[rad/s^2] Acceleration limit of every joint unless given (spec section 4's first sweep value)."""
DEFAULT_JERK = 100.0
"""[rad/s^3] Jerk limit of every joint unless given."""


@dataclass(frozen=True)
class LandingDecomposition:
    """Where the landing error comes from; landing shifts are (2,) vectors [m] on z = 0 that add up
    to ``simulated landing - planned landing``.

    tracking: joint position error ``q_error`` (n,) [rad] and speed error ``qdot_error`` (n,)
    [rad/s] of the simulated arm at the release (simulated - planned), and ``tracking_shift``, the
    landing shift they cause (ballistic landing of the site's simulated release state - planned).
    grip: ball centre minus site at the release, ``ball_position_error`` (3,) [m] and
    ``ball_velocity_error`` (3,) [m/s], and ``grip_shift`` (ballistic landing of the ball's release
    state - that of the site's). flight: ``flight_shift``, simulated landing - ballistic landing of
    the ball's own simulated release state (what the integrator adds in flight).
    """

    q_error: np.ndarray
    qdot_error: np.ndarray
    tracking_shift: np.ndarray
    ball_position_error: np.ndarray
    ball_velocity_error: np.ndarray
    grip_shift: np.ndarray
    flight_shift: np.ndarray

    def to_dict(self) -> dict:
        n = np.linalg.norm
        return jsonable({
            "tracking": {"q_error": self.q_error, "qdot_error": self.qdot_error,
                         "max_abs_q_error": float(np.max(np.abs(self.q_error))),
                         "max_abs_qdot_error": float(np.max(np.abs(self.qdot_error))),
                         "landing_shift": self.tracking_shift, "landing_shift_norm": float(n(self.tracking_shift))},
            "ball_vs_site": {"position_error": self.ball_position_error,
                             "velocity_error": self.ball_velocity_error,
                             "position_error_norm": float(n(self.ball_position_error)),
                             "velocity_error_norm": float(n(self.ball_velocity_error)),
                             "landing_shift": self.grip_shift, "landing_shift_norm": float(n(self.grip_shift))},
            "flight": {"landing_shift": self.flight_shift, "landing_shift_norm": float(n(self.flight_shift))},
        })


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """One validated throw.

    planned: the KTOP solution (release state, analytic landing and distance Dc); trajectory: the
    Ruckig trajectory through it, ``margins`` its worst margin per limit (negative: violated) and
    ``within_limits``; rollout: the simulation; landing (2,) [m] and distance [m]: where the ball
    centre crossed z = 0 in the simulation and its distance from the base; landing_error [m]: distance
    between the planned and the simulated landing points; decomposition: where that error comes from;
    torques: peak torque [N m] and mechanical power [W] per joint over the whole simulated throw,
    as commanded (never clipped), against the actuators' torque limits; timings: wall-clock seconds
    of the stages (optimise, plan, simulate); torque_scale: the factor on the acceleration and jerk
    limits when the throw was made torque-feasible, else None.
    """

    arm: str
    planned: ThrowSolution
    trajectory: ThrowTrajectory
    margins: LimitMargins
    within_limits: bool
    rollout: Rollout
    landing: np.ndarray
    distance: float
    landing_error: float
    decomposition: LandingDecomposition
    torques: TorqueReport
    timings: dict
    torque_scale: float | None = None

    def to_dict(self) -> dict:
        r = self.rollout
        return jsonable({
            "arm": self.arm,
            "planned": self.planned.to_dict(),
            "trajectory": {"duration": self.trajectory.duration, "release_time": self.trajectory.release_time,
                           "within_limits": bool(self.within_limits), "margins": self.margins.to_dict(),
                           "q_start": self.trajectory.q_start, "q_end": self.trajectory.q_end},
            "simulated": {"landing": self.landing, "distance": self.distance,
                          "landing_time": r.landing_time, "flight_time": r.landing_time - r.release_time,
                          "release_position": r.ball_release_position,
                          "release_velocity": r.ball_release_velocity,
                          "timestep": r.timestep, "steps": r.n_steps, "release_step": r.release_index},
            "landing_error": self.landing_error,
            "decomposition": self.decomposition.to_dict(),
            "torques": self.torques.to_dict(),
            "within_torque_limits": bool(self.torques.within_limits),
            "torque_scale": self.torque_scale,
            "timings": self.timings,
        })


def check_scene(arm: Arm, timestep: float | None = None, integrator: str | None = None) -> None:
    """Raise ModelError unless the arm's model can validate a throw: a ball and its grip
    (:func:`simthrow.model.scene.find_ball`) and the ballistics' gravity."""
    model = prepare_model(arm, timestep, integrator)
    find_ball(model, arm.chain, body=BALL_BODY, weld=GRIP)
    gravity = np.asarray(model.opt.gravity, dtype=float)
    if not np.allclose(gravity, [0.0, 0.0, -ballistics.G], rtol=0.0, atol=1e-12):
        raise ModelError(f"the model's gravity is {gravity.tolist()}; the analytic landing point assumes "
                         f"(0, 0, -{ballistics.G}) m/s^2 (option gravity=\"0 0 -{ballistics.G}\")")


def trajectory_limits(arm: Arm, accel=None, jerk=None) -> tuple:
    """(accel, jerk) a validated throw uses: the given ones; with accel None the model's own
    acceleration limit (and its jerk limit, or none, unless jerk is given), or DEFAULT_ACCEL and
    DEFAULT_JERK for a model without one."""
    if accel is not None:
        return accel, jerk
    if arm.limits.accel is not None:
        return arm.limits.accel, arm.limits.jerk if jerk is None else jerk
    return DEFAULT_ACCEL, DEFAULT_JERK if jerk is None else jerk


def decompose(planned_landing, rollout: Rollout, q_planned, qdot_planned) -> LandingDecomposition:
    """Split ``rollout.landing_point - planned_landing`` into tracking, grip and flight shifts."""
    site_landing = ballistics.landing_point(rollout.site_release_position, rollout.site_release_velocity)
    ball_landing = ballistics.landing_point(rollout.ball_release_position, rollout.ball_release_velocity)
    if not (np.all(np.isfinite(site_landing)) and np.all(np.isfinite(ball_landing))):
        raise SimulationError("the simulated release state does not reach the landing plane")
    return LandingDecomposition(
        q_error=rollout.release_q - np.asarray(q_planned, dtype=float),
        qdot_error=rollout.release_qd - np.asarray(qdot_planned, dtype=float),
        tracking_shift=site_landing - np.asarray(planned_landing, dtype=float),
        ball_position_error=rollout.ball_release_position - rollout.site_release_position,
        ball_velocity_error=rollout.ball_release_velocity - rollout.site_release_velocity,
        grip_shift=ball_landing - site_landing,
        flight_shift=rollout.landing_point - ball_landing)


def validate(arm: Arm, accel=None, jerk=None, *, seed: int = 0, qdot_max=None,
             solution: ThrowSolution | None = None, timestep: float | None = None,
             integrator: str | None = None, gains: Gains = Gains(),
             release_offset: int = 0) -> ValidationReport:
    """Optimise, plan, check, simulate and compare one throw of ``arm``.

    accel [rad/s^2] and jerk [rad/s^3]: scalar or per-joint limits. When accel is None the model's
    own acceleration limit is used (with its own jerk limit, or none) if it has one, else
    DEFAULT_ACCEL with DEFAULT_JERK; a jerk given without accel applies on top; seed: of the multi-start KTOP solve; qdot_max: speed limit override [rad/s];
    solution: a KTOP solution to validate instead of optimising one (its own limits are used);
    timestep [s], integrator: simulate with another timestep or integrator than the model's;
    gains, release_offset: see :func:`simthrow.simulate.rollout.simulate`.

    Raises ModelError for a model without a ball, grip or motors, InfeasibleError when no throw
    within the limits reaches the landing plane, SimulationError when the simulation goes unstable.
    """
    arm = with_ball(arm)
    check_scene(arm, timestep, integrator)
    accel, jerk = trajectory_limits(arm, accel, jerk)
    timings = {}
    t0 = time.perf_counter()
    if solution is None:
        solution = optimize(arm, "ktop", accel=accel, jerk=jerk, qdot_max=qdot_max, seed=seed)
    elif solution.problem != "ktop" or solution.accel is None:
        raise InfeasibleError("validate needs a KTOP solution (it has the acceleration limits the trajectory needs)")
    if not solution.valid:
        raise InfeasibleError(f"no release state of arm {arm.name!r} within these limits reaches the landing plane")
    timings["optimize"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    limits = solution.limits()
    trajectory = plan_throw(solution.q, solution.qdot, limits)
    margins = trajectory.check(limits)
    timings["plan"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    rollout = simulate(arm, trajectory, timestep=timestep, integrator=integrator, gains=gains,
                       release_offset=release_offset)
    timings["simulate"] = time.perf_counter() - t0

    planned_landing = np.array(solution.landing, dtype=float)
    decomposition = decompose(planned_landing, rollout, solution.q, solution.qdot)
    landing = rollout.landing_point
    return ValidationReport(
        arm=arm.name, planned=solution, trajectory=trajectory, margins=margins, within_limits=margins.ok(),
        rollout=rollout, landing=landing, distance=float(np.linalg.norm(landing)),
        landing_error=float(np.linalg.norm(landing - planned_landing)), decomposition=decomposition,
        torques=rollout_torques(arm, rollout), timings=timings)
