"""The throw pipeline as library functions: :func:`plan` (optimise the KTOP release state, plan the
Ruckig trajectory through it, check it against every limit) and :func:`run` (execute it in MuJoCo,
compare where the ball really lands with the landing point predicted for the planned release state,
and give a verdict). Both take one :class:`simthrow.pipeline.config.ThrowConfig`; the command line,
the benchmarks and the experiments call them.

Verdict
-------
A validation is a claim: the report lists what was compared, the bound, and whether it held
(:class:`Verdict`). It passes when the simulated landing is within ``config.tolerance`` of the
prediction and the planned trajectory stays within every kinematic limit; with
``config.torque_feasible`` the planned torques must also fit the actuators. The command line exits
with 1 when it does not pass (2 stays for bad input).

The landing error is split into three parts whose vectors add up to it exactly:

    simulated - planned = (simulated - ballistic(ball at release))        flight
                        + (ballistic(ball) - ballistic(site at release))   ball versus site (grip)
                        + (ballistic(site) - planned)                      arm tracking

where ballistic(x) is the analytic landing point (Eq. 6, 7) of a release state x, "ball" is the
ball centre's simulated state at the release instant and "site" the end-effector site's, computed
from the simulated joint positions and speeds.

In air (``config.flight`` a :class:`simthrow.flight.DragFlight`) ballistic(x) is the drag model's
landing of x instead (with Magnus lift: of x and its angular velocity, the ball's own simulated one
for "ball", the hand's sum_k qdot_k a_k for "site"), so the three parts still add up exactly, and a
fourth figure stands beside them: ``air``, simulated landing - vacuum landing of the ball's release
state, how far the air moved the ball. The scene then flies the chosen ball through MuJoCo's fluid
model (:func:`simthrow.flight.drag.mujoco_fluid`), the arm's links kept out of the air.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from simthrow.errors import InfeasibleError, ModelError, SimulationError
from simthrow.flight import POINT, DragFlight, FlightModel, mujoco_fluid
from simthrow.flight import vacuum as ballistics
from simthrow.io import jsonable
from simthrow.model.arm import Arm
from simthrow.model.limits import DEFAULT_ACCEL, DEFAULT_JERK, LimitOverrides, Limits, resolve_limits
from simthrow.model.motors import joint_actuators
from simthrow.model.scene import Fluid, ThrowScene, build_scene
from simthrow.optimize.solution import ThrowSolution
from simthrow.pipeline.config import ThrowConfig, VideoOptions
from simthrow.pipeline.ktop import FloorClearance, clear_ktop, floor_clearance
from simthrow.pipeline.torque_feasible import TorqueFeasibleThrow, farthest_torque_feasible
from simthrow.render.frames import FrameSource
from simthrow.render.overlay import summary_lines
from simthrow.render.video import (
    RenderInfo,
    check_camera,
    check_video_options,
    check_video_path,
    check_workers,
    render_throw,
    start_frames,
)
from simthrow.simulate.control import with_motors
from simthrow.simulate.dynamics import TorqueReport, full_mass, rollout_torques, summarise, torque_limits
from simthrow.simulate.learning import learn_stream
from simthrow.simulate.release import ReleaseEvent
from simthrow.simulate.rollout import Gains, NoLandingError, Rollout, simulate
from simthrow.trajectory.throw import LimitMargins, ThrowTrajectory, plan_throw

__all__ = ["DEFAULT_ACCEL", "DEFAULT_JERK", "Check", "LandingDecomposition", "ThrowPlan", "ValidationReport",
           "Verdict", "check_scene", "decompose", "plan", "run", "validate"]


@dataclass(frozen=True, eq=False)
class ThrowPlan:
    """A planned throw: solution (the release state and its predicted landing), limits (those it was
    solved and planned under), trajectory (rest -> release -> rest) and its worst margin per limit;
    torque_search: the torque-feasible search when the config asked for one (its scale is
    ``torque_scale``); timings: wall-clock seconds of the stages [s]."""

    arm: str
    solution: ThrowSolution
    limits: Limits
    trajectory: ThrowTrajectory
    margins: LimitMargins
    torque_search: TorqueFeasibleThrow | None
    timings: dict
    clearance: FloorClearance | None = None
    notes: tuple = ()

    @property
    def within_limits(self) -> bool:
        return self.margins.ok()

    @property
    def torque_scale(self) -> float | None:
        return None if self.torque_search is None else self.torque_search.scale


@dataclass(frozen=True)
class Check:
    """One compared quantity of a validation: name, value and bound in ``unit``, passed."""

    name: str
    value: float
    bound: float
    unit: str
    passed: bool
    what: str

    def to_dict(self) -> dict:
        return jsonable({"name": self.name, "value": self.value, "bound": self.bound, "unit": self.unit,
                         "passed": self.passed, "what": self.what})


@dataclass(frozen=True)
class Verdict:
    """The checks of a validation; it passes when every one does."""

    checks: tuple

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def failed(self) -> tuple:
        return tuple(c for c in self.checks if not c.passed)

    def to_dict(self) -> dict:
        return {"passed": self.passed, "checks": [c.to_dict() for c in self.checks]}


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
    air_shift: np.ndarray | None = None

    def to_dict(self) -> dict:
        n = np.linalg.norm
        extra = {} if self.air_shift is None else {
            "air": {"landing_shift": self.air_shift, "landing_shift_norm": float(n(self.air_shift)),
                    "what": "simulated landing - vacuum landing of the ball's simulated release state"}}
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
        } | extra)


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """One validated throw.

    planned: the KTOP solution (release state, predicted landing and distance Dc); trajectory: the
    Ruckig trajectory through it, ``margins`` its worst margin per limit (negative: violated) and
    ``within_limits``; rollout: the simulation; landing (2,) [m] and distance [m]: where the ball
    centre crossed z = 0 in the simulation and its distance from the base; landing_error [m]: distance
    between the planned and the simulated landing points; decomposition: where that error comes from;
    torques: peak torque [N m] and mechanical power [W] per joint over the whole simulated throw,
    as commanded (never clipped), against the actuators' torque limits; timings: wall-clock seconds
    of the stages (optimise, plan, simulate); torque_scale: the factor on the acceleration and jerk
    limits when the throw was made torque-feasible, else None; verdict: what was compared and whether
    it held (``passed``); tolerance [m]: the landing-error bound; video: what was rendered, or None;
    release: when the gripper was commanded and let go (:class:`simthrow.simulate.release.ReleaseEvent`);
    release_landing_errors: with a gripper latency, the landing error [m] with compensation (key True)
    and without (False), the same jitter draw in both (one extra rollout), else None;
    controller: the controller's settings and how closely it tracked (``tracking``); notes: what
    simthrow changed on the model to run it (e.g. motors swapped in for position servos).
    gripper: with a release by the fingers or the cup, the gripper and its hold check (None for the
    weld); gripper_release: the ball's state measured at contact loss
    (:class:`simthrow.simulate.grasp.ReleaseState`); weld_landing (2,) [m]: the same plan released by
    the weld at the planned instant, simulated in the same run. compensation: with a gripper and
    ``compensate``, the target, the aim point and every throw of the compensation (the landing error
    is then measured against the target, and ``planned`` is the aimed throw that ran).
    """

    arm: str
    planned: ThrowSolution
    trajectory: ThrowTrajectory
    margins: LimitMargins
    within_limits: bool
    rollout: Rollout | None
    landing: np.ndarray | None
    distance: float
    landing_error: float
    decomposition: LandingDecomposition | None
    torques: TorqueReport
    timings: dict
    verdict: Verdict
    tolerance: float
    torque_scale: float | None = None
    video: RenderInfo | None = None
    release: ReleaseEvent | None = None
    release_landing_errors: dict | None = None
    controller: dict | None = None
    notes: tuple = ()
    flight: FlightModel | None = None
    vacuum_distance: float | None = None
    release_angular_velocity: np.ndarray | None = None
    plan: ThrowPlan | None = None
    scene_info: dict | None = None
    gripper: dict | None = None
    gripper_release: Any = None
    weld_landing: np.ndarray | None = None
    compensation: dict | None = None

    @property
    def in_air(self) -> bool:
        return isinstance(self.flight, DragFlight)

    @property
    def passed(self) -> bool:
        return self.verdict.passed

    def to_dict(self) -> dict:
        r = self.rollout
        if r is None or self.decomposition is None or self.landing is None:
            return self._failed_dict()
        out: dict[str, Any] = {
            "arm": self.arm,
            "passed": self.passed,
            "tolerance": self.tolerance,
            "verdict": self.verdict.to_dict(),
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
        }
        if self.release is not None:
            out["release"] = self.release.to_dict()
            if self.gripper_release is not None:
                out["release"].update(self.gripper_release.to_dict())
                out["release"]["first_contact_loss_time"] = r.first_contact_loss
                out["release"]["recontacts"] = list(r.recontacts)
            if self.release_landing_errors is not None:  # with a latency: both choices, same jitter draw
                out["release"]["landing_error_compensated"] = self.release_landing_errors[True]
                out["release"]["landing_error_uncompensated"] = self.release_landing_errors[False]
        if self.controller is not None:
            out["controller"] = self.controller
        if self.gripper is not None:
            out["gripper"] = self.gripper
        if self.weld_landing is not None:
            planned = np.asarray(self.planned.landing, dtype=float)
            out["weld_landing"] = {
                "landing": self.weld_landing, "distance": float(np.linalg.norm(self.weld_landing)),
                "landing_error": float(np.linalg.norm(self.weld_landing - planned)),
                "gripper_minus_weld": self.landing - self.weld_landing,
                "what": "the same plan released by the weld at the planned instant, simulated in the same run"}
        if self.compensation is not None:
            out["compensation"] = self.compensation
        if self.notes:
            out["notes"] = list(self.notes)
        if isinstance(self.flight, DragFlight):  # self.in_air
            out["ball"] = self.flight.ball.to_dict()
            out["air"] = self.flight.air.to_dict()
            out["flight"] = self.flight.name
            out["vacuum_distance"] = self.vacuum_distance
            out["simulated"]["release_angular_velocity"] = self.release_angular_velocity
        if self.video is not None:
            out["video"] = self.video.to_dict()
        out.update(self._plan_dict())
        if r.contacts:
            out["simulated"]["contacts"] = [{"time": t, "body1": b1, "body2": b2, "depth": d}
                                            for t, b1, b2, d in r.contacts]
        return jsonable(out)

    def _plan_dict(self) -> dict:
        out: dict[str, Any] = {}
        if self.scene_info is not None:
            out["scene"] = self.scene_info
        plan = self.plan
        if plan is not None and plan.clearance is not None:
            out["clearance"] = plan.clearance.to_dict()
        if plan is not None and plan.torque_search is not None:
            search = plan.torque_search
            out["torque_search"] = {"scale": search.scale, "speed_scale": search.speed_scale,
                                    "feasible": search.feasible,
                                    "dominant": [{"joint": self.planned.joint_names[i], "term": term, "parts": parts}
                                                 for i, term, parts in search.dominant],
                                    "steps": len(search.tried)}
        return out

    def _failed_dict(self) -> dict:
        """The report of a throw whose simulation did not end with a landing (``passed`` false)."""
        r = self.rollout
        out: dict[str, Any] = {
            "arm": self.arm, "passed": self.passed, "tolerance": self.tolerance,
            "verdict": self.verdict.to_dict(), "planned": self.planned.to_dict(),
            "trajectory": {"duration": self.trajectory.duration, "release_time": self.trajectory.release_time,
                           "within_limits": bool(self.within_limits), "margins": self.margins.to_dict(),
                           "q_start": self.trajectory.q_start, "q_end": self.trajectory.q_end},
            "simulated": None if r is None else {
                "landing": None, "distance": None, "release_position": r.ball_release_position,
                "release_velocity": r.ball_release_velocity, "timestep": r.timestep, "steps": r.n_steps,
                "release_step": r.release_index,
                "contacts": [{"time": t, "body1": b1, "body2": b2, "depth": d} for t, b1, b2, d in r.contacts]},
            "landing_error": None, "decomposition": None, "torques": self.torques.to_dict(),
            "within_torque_limits": bool(self.torques.within_limits), "torque_scale": self.torque_scale,
            "timings": self.timings,
        }
        if self.gripper is not None:
            out["gripper"] = self.gripper
        if self.notes:
            out["notes"] = list(self.notes)
        out.update(self._plan_dict())
        return jsonable(out)


def check_scene(scene: ThrowScene) -> None:
    """Raise ModelError unless the scene's gravity is the ballistics' (its ball, grip and motors are
    checked when it is built, :func:`simthrow.model.scene.build_scene`)."""
    gravity = np.asarray(scene.model.opt.gravity, dtype=float)
    if not np.allclose(gravity, [0.0, 0.0, -ballistics.G], rtol=0.0, atol=1e-12):
        raise ModelError(f"the model's gravity is {gravity.tolist()}; the analytic landing point assumes "
                         f"(0, 0, -{ballistics.G}) m/s^2 (option gravity=\"0 0 -{ballistics.G}\")")


def decompose(planned_landing, rollout: Rollout, q_planned, qdot_planned, flight: FlightModel | None = None,
              ball_spin=None, site_spin=None) -> LandingDecomposition:
    """Split ``rollout.landing_point - planned_landing`` into tracking, grip and flight shifts; in air
    (``flight`` a DragFlight) with the drag model's landings, the ball's simulated angular velocity
    ``ball_spin`` (3,) and the hand's ``site_spin`` (3,) [rad/s], plus the air shift."""
    if isinstance(flight, DragFlight):
        return _decompose_in_air(planned_landing, rollout, q_planned, qdot_planned, flight, ball_spin, site_spin)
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


def _decompose_in_air(planned_landing, rollout: Rollout, q_planned, qdot_planned, flight: DragFlight,
                      ball_spin, site_spin) -> LandingDecomposition:
    site = flight.landing(rollout.site_release_position, rollout.site_release_velocity, site_spin)
    ball = flight.landing(rollout.ball_release_position, rollout.ball_release_velocity, ball_spin)
    vac = ballistics.landing_point(rollout.ball_release_position, rollout.ball_release_velocity)
    if not (site.valid and ball.valid and np.all(np.isfinite(vac))):
        raise SimulationError("the simulated release state does not reach the landing plane")
    return LandingDecomposition(
        q_error=rollout.release_q - np.asarray(q_planned, dtype=float),
        qdot_error=rollout.release_qd - np.asarray(qdot_planned, dtype=float),
        tracking_shift=site.point - np.asarray(planned_landing, dtype=float),
        ball_position_error=rollout.ball_release_position - rollout.site_release_position,
        ball_velocity_error=rollout.ball_release_velocity - rollout.site_release_velocity,
        grip_shift=ball.point - site.point,
        flight_shift=rollout.landing_point - ball.point,
        air_shift=rollout.landing_point - vac)


def release_spins(arm: Arm, rollout: Rollout) -> tuple:
    """Angular velocity (3,) [rad/s] in the world frame of the ball at the release (its free joint's,
    rotated from the ball frame) and of the hand (sum_k qdot_k a_k of the simulated joint state)."""
    k = rollout.release_index
    bq, bv = rollout.ball_qpos_adr, rollout.ball_dof_adr
    qpos = rollout.qpos[k, bq:bq + 7] if rollout.release_ball_qpos is None else rollout.release_ball_qpos
    qvel = rollout.qvel[k, bv:bv + 6] if rollout.release_ball_qvel is None else rollout.release_ball_qvel
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, qpos[3:7])
    ball = rot.reshape(3, 3) @ qvel[3:6]
    st = arm.chain.state(rollout.release_q, rollout.release_qd)
    hand = np.einsum("k,kc->c", rollout.release_qd, st.axes[0])
    return ball, hand


def scene_for(arm: Arm, config: ThrowConfig, *, arm_in_air: bool = False) -> ThrowScene:
    """The run's throwing scene: the configured timestep and integrator, the chosen ball's mass, radius
    and inertia (the arm's own scene for the study's point mass in vacuum, so that every study number
    stays), and in air MuJoCo's fluid model on the ball (:func:`simthrow.flight.drag.mujoco_fluid`)
    with the arm's links kept out of it (``arm_in_air`` lets them feel it, to measure the effect)."""
    in_air = isinstance(config.flight, DragFlight)
    if config.ball == POINT and not in_air:
        return build_scene(arm, timestep=config.scene_timestep, integrator=config.scene_integrator)
    ball = config.ball
    assert ball is not None  # ThrowConfig takes the drag model's ball when none is given
    fluid = None
    if isinstance(config.flight, DragFlight):  # in_air
        fl = mujoco_fluid(config.flight.ball, config.flight.air, config.flight.magnus)
        fluid = Fluid(fl["density"], fl["viscosity"], fl["fluidcoef"], arm=arm_in_air)
    return build_scene(arm, timestep=config.scene_timestep, integrator=config.scene_integrator,
                       ball_radius=ball.radius,
                       ball_mass=ball.mass, ball_inertia=ball.inertia, fluid=fluid)


def _check_solution(arm: Arm, solution: ThrowSolution) -> None:
    if solution.problem != "ktop" or solution.accel is None:
        raise InfeasibleError("a planned throw needs a KTOP solution (it has the acceleration limits the "
                              "trajectory needs)")
    if not solution.valid:
        raise InfeasibleError(f"no release state of arm {arm.name!r} within these limits reaches the landing plane")
    if tuple(solution.joint_names) != tuple(arm.joint_names):
        raise InfeasibleError(f"the solution is for joints {', '.join(solution.joint_names)}, arm {arm.name!r} "
                              f"has {', '.join(arm.joint_names)}")


def plan(arm: Arm, config: ThrowConfig = ThrowConfig(), *, solution: ThrowSolution | None = None,
         scene: ThrowScene | None = None) -> ThrowPlan:
    """Optimise (unless ``solution`` is given: a KTOP solution of this arm, for instance an aimed
    throw), then plan and check the trajectory, once. With ``config.torque_feasible`` the
    acceleration and jerk limits are scaled down until the planned torques fit (the search plans
    each candidate's trajectory; the chosen one is reused, not planned again); its inverse dynamics
    use ``scene`` (the run's :func:`simthrow.model.scene.build_scene`), or a scene built for it."""
    timings = {}
    search = None
    notes = []
    t0 = time.perf_counter()
    assert config.ball is not None  # ThrowConfig always sets one
    radius = config.ball.radius
    clearance = None
    if solution is not None:
        _check_solution(arm, solution)
        limits = solution.limits
        trajectory = None
    else:
        limits = resolve_limits(arm.limits, config.limits, purpose="trajectory")
        feasible = config.torque_feasible
        if feasible and torque_limits(arm) is None:
            notes.append("torque-feasible: the model gives no torque limit anywhere (no actuator forcerange, "
                         "joint actuatorfrcrange or torque in a limit file), so the throw is planned unscaled")
            feasible = False
        if feasible:
            scene = scene if scene is not None else scene_for(arm, config)
            if not config.gripper.weld:  # the motors carry the gripper too
                from simthrow.pipeline.gripper_release import planning_scene

                scene = planning_scene(scene, config.gripper)
                notes.append(f"torque-feasible: the search's inverse dynamics carry the {config.gripper.mechanism} "
                             "(in the hand's own frame: the throw's frame is chosen from the plan)")
            search = farthest_torque_feasible(arm, limits, seed=config.seed, scene=scene, flight=config.flight,
                                              ball_radius=radius)
            solution, trajectory, clearance = search.solution, search.trajectory, search.clearance
            timings["torque search"] = time.perf_counter() - t0
            if search.speed_scale < 1.0:
                notes.append(f"torque-feasible: speed limits scaled by {search.speed_scale:.3g} as well "
                             "(velocity-dependent torques alone exceeded the limits)")
        else:
            solution, trajectory, clearance = clear_ktop(arm, limits, seed=config.seed, flight=config.flight,
                                                         ball_radius=radius)
            timings["optimize"] = time.perf_counter() - t0
        _check_solution(arm, solution)
        limits = solution.limits
    t0 = time.perf_counter()
    if trajectory is None:  # a given solution (an aimed throw): plan it and measure its clearance
        trajectory = plan_throw(solution.q, solution.qdot, limits)
        clearance = floor_clearance(arm, trajectory, radius)
    margins = trajectory.check(limits)
    timings["plan"] = time.perf_counter() - t0
    return ThrowPlan(arm=arm.name, solution=solution, limits=limits, trajectory=trajectory, margins=margins,
                     torque_search=search, timings=timings, clearance=clearance, notes=tuple(notes))


def _check_video(video: VideoOptions, model) -> None:
    check_video_path(video.path)
    check_video_options(fps=video.fps, width=video.width, height=video.height, slowmo=video.slowmo,
                        suffix=video.path.suffix)
    if video.camera is not None:
        check_camera(model, video.camera)
    check_workers(video.workers)


def verdict_of(landing_error: float, margins: LimitMargins, torques: TorqueReport, config: ThrowConfig, *,
               clearance: FloorClearance | None = None, contacts: tuple | None = None,
               failure: str | None = None, torque_search: TorqueFeasibleThrow | None = None,
               joint_names: tuple = (), clipped: bool = False) -> Verdict:
    """The checks of a validation (see the module docstring): the landing error against the tolerance
    (or, where the simulation ended without a landing, a failed ``simulation`` check with the reason),
    the trajectory's worst limit margin, with ``torque_feasible`` the torque ratio (with the search's
    diagnosis where no scaling fits), on a floor the least ``clearance`` of the planned trajectory, and
    the ``contacts`` the rollout saw (self-collision, the arm against the floor or its surroundings).
    ``clipped``: the model itself clips the chain's torques (a joint's ``actuatorfrcrange``, or an
    actuator's force range with ``forcelimited``): the torque ratio is then checked in every
    validation, since a demand beyond it is not what MuJoCo applies."""
    checks = []
    if failure is not None:
        checks.append(Check("simulation", 1.0, 0.0, "failures", False, failure))
    checks += [
        Check("landing_error", landing_error, config.tolerance, "m", bool(landing_error <= config.tolerance),
              "distance between the simulated landing and the landing predicted for the planned release state"),
        Check("trajectory_margin", min(m for m in (margins.position, margins.velocity, margins.acceleration,
                                                    margins.jerk) if m is not None),
              0.0, "limit units", bool(margins.ok()),
              "worst margin of the planned trajectory to its position, velocity, acceleration and jerk limits"),
    ]
    if (config.torque_feasible or clipped) and torques.torque_limit is not None:
        assert torques.worst_ratio is not None  # set whenever a joint has a torque limit
        what = "largest simulated motor torque over the joint's torque limit"
        if clipped and not config.torque_feasible:
            what += " (the model clips its joints' torque there; --torque-feasible plans a throw within it)"
        if torque_search is not None and not torque_search.feasible:
            what += ("; no scaling of the acceleration, jerk and speed limits fits: "
                     + torque_search.diagnosis(joint_names))
        checks.append(Check("torque_ratio", torques.worst_ratio, 1.0, "x limit", bool(torques.within_limits), what))
    if clearance is not None:
        checks.append(Check("clearance", clearance.least, 0.0, "m", bool(clearance.least >= 0.0),
                            f"least height above the floor at z = {clearance.floor:g} m of the held ball and the "
                            f"arm's collision geometry along the planned trajectory (lowest: {clearance.body} at "
                            f"t = {clearance.time:.3f} s)"))
    if contacts is not None:
        what = "contacts of the arm with itself, the floor or its surroundings during the rollout"
        if contacts:
            what += ": " + "; ".join(f"{b1} - {b2} at t = {t:.3f} s ({depth * 1e3:.1f} mm deep)"
                                     for t, b1, b2, depth in contacts)
        checks.append(Check("contacts", float(len(contacts)), 0.0, "body pairs", not contacts, what))
    return Verdict(tuple(checks))


def run(arm: Arm, config: ThrowConfig = ThrowConfig(), *, planned: ThrowPlan | None = None,
        release_offset: int = 0, target=None) -> ValidationReport:
    """Plan (unless ``planned`` is given), simulate and compare one throw of ``arm`` under ``config``;
    render it when ``config.video`` is set. ``release_offset``: release that many steps after (or
    before) the planned instant, for tests of the timing. target (2,) [m]: with a gripper and
    compensation, the landing to make up the gripper's miss against (default: the plan's landing;
    :func:`simthrow.pipeline.gripper_release.gripper_throw`).

    Raises ModelError for a model without a ball, grip or motors, InfeasibleError when no throw
    within the limits reaches the landing plane, SimulationError when the simulation goes unstable,
    RenderError for video options that cannot work (before any work is done).
    """
    notes = []
    if config.controller is None:
        arm, swapped = with_motors(arm)
        if swapped:
            notes.append(f"computed torque needs motors: actuators {', '.join(swapped)} were swapped for "
                         "motors (gear and force range kept) on a copy of the model")
    scene = scene_for(arm, config)  # once per run
    check_scene(scene)
    scene, stiff = _servo_scene(arm, config, scene)
    notes = list(arm.notes) + notes + list(scene.held) + ([stiff] if stiff else [])
    source = None
    if config.video is not None:
        v = config.video
        _check_video(v, scene.model)
        # The rendering lanes start up (about 0.5 s of CPU each) while the throw is planned and simulated
        # (a gripper's scene is built after the plan: its video starts its own lanes).
        if config.gripper.weld:
            source = start_frames(scene.model, v.width, v.height, v.workers)
    try:
        return _run(arm, config, scene, planned, release_offset, notes, source, target)
    finally:
        if source is not None:
            source.close()


def _run(arm: Arm, config: ThrowConfig, scene: ThrowScene, planned: ThrowPlan | None, release_offset: int,
         notes: list[str], source: FrameSource | None, aim_target=None) -> ValidationReport:
    """The body of :func:`run` once the scene is built and checked (and the video's lanes started)."""
    planned = planned if planned is not None else plan(arm, config, scene=scene)
    timings = dict(planned.timings)
    solution = planned.solution
    t0 = time.perf_counter()
    event = config.release.draw(planned.trajectory.release_time, config.seed)
    kwargs: dict[str, Any] = dict(scene=scene, gains=config.gains, release_offset=release_offset,
                  release_time=None if config.release.ideal else event.actual_release_time)
    control, learned = config.controller, None
    rollout: Rollout | None
    setup = None
    weld_rollout: Rollout | None = None
    uncompensated: Rollout | None = None
    prediction = None
    compensation = None
    target = None  # [m] what the gripper-released landing is measured against (None: the plan's landing)
    try:
        if not config.gripper.weld:
            from simthrow.pipeline.gripper_release import gripper_throw

            def simulate_with(gsetup, gplan, command_time):
                return simulate(arm, gplan.trajectory, **(kwargs | {"scene": gsetup.scene, "release_offset": 0,
                                                                    "release_time": command_time}),
                                mechanism=gsetup.mechanism())

            offset = release_offset * scene.timestep
            compensate = config.release.compensate
            thrown = gripper_throw(scene, config.gripper, planned, simulate_with, command_offset=offset,
                                   compensate=compensate, target=aim_target,
                                   retarget=_retarget(arm, config, planned) if compensate else None)
            if compensate:  # the same gripper commanded at the planned instant of the first plan, beside it
                uncompensated = gripper_throw(scene, config.gripper, planned, simulate_with,
                                              command_offset=offset).rollout
            planned, setup, rollout, prediction = thrown.planned, thrown.setup, thrown.rollout, thrown.prediction
            solution, target, compensation = planned.solution, thrown.target, thrown.compensation_dict()
            weld_rollout = simulate(arm, planned.trajectory, **kwargs)  # the weld at the planned instant
        elif control is not None and control.correction == "learn":
            learned = learn_stream(arm, planned.trajectory, control, solution.landing,
                                   iterations=control.iterations, **kwargs)
            rollout = learned.rollout
        else:
            rollout = simulate(arm, planned.trajectory, controller=control,
                               release_on_state=control is not None and control.correction == "release-on-state",
                               **kwargs)
    except NoLandingError as exc:  # a failed throw is a report, not an error
        timings["simulate"] = time.perf_counter() - t0
        return _failed(arm, config, scene, planned, notes, timings, str(exc), exc.rollout)
    except SimulationError as exc:
        timings["simulate"] = time.perf_counter() - t0
        return _failed(arm, config, scene, planned, notes, timings, str(exc), None)
    if control is not None and control.correction == "release-on-state":
        t_r = planned.trajectory.release_time
        event = ReleaseEvent(latency=0.0, jitter=0.0, compensated=False, command_time=rollout.release_time,
                             actual_release_time=rollout.release_time, planned_release_time=t_r,
                             error=rollout.release_time - t_r)
    timings["simulate"] = time.perf_counter() - t0
    if setup is not None:
        state = rollout.release_state
        t_r = planned.trajectory.release_time
        latency = setup.choice.fingers.latency if setup.choice.fingers is not None else 0.0
        event = ReleaseEvent(latency=latency, jitter=0.0, compensated=config.release.compensate,
                             command_time=state.command_time,
                             actual_release_time=state.contact_loss_time, planned_release_time=t_r,
                             error=state.contact_loss_time - t_r)

    planned_landing = np.array(solution.landing if target is None else target, dtype=float)
    alternative = None
    if config.release.latency > 0.0 and control is None:
        # The same throw with the other choice of compensation and the same jitter draw: the landing
        # error with and without sending the command early, side by side (one more rollout).
        other = dataclasses.replace(config.release, compensate=not config.release.compensate)
        other_event = other.event(planned.trajectory.release_time, event.error)
        other_rollout = simulate(arm, planned.trajectory, release_time=other_event.actual_release_time,
                                 **{k: v for k, v in kwargs.items() if k != "release_time"})
        other_error = float(np.linalg.norm(other_rollout.landing_point - planned_landing))
        alternative = (other.compensate, other_error)
    ball_spin, hand_spin = release_spins(arm, rollout)
    decomposition = decompose(np.array(solution.landing, dtype=float), rollout, solution.q, solution.qdot,
                              config.flight, ball_spin=ball_spin, site_spin=hand_spin)
    landing = rollout.landing_point
    assert landing is not None  # simulate raises NoLandingError otherwise
    landing_error = float(np.linalg.norm(landing - planned_landing))
    if control is None:
        torques = rollout_torques(arm, rollout)
        controller: dict[str, Any] = {"name": "computed-torque"}
    else:
        torques = summarise(arm, rollout.times, rollout.joint_torque, rollout.qd)  # applied (servo-clipped)
        moving = (rollout.times >= 0.0) & (rollout.times <= rollout.release_time)
        controller = {"name": "position", **control.to_dict(),
                      "tracking": {"max_abs_q_error": float(np.max(np.abs(rollout.q - rollout.q_ref)[moving])),
                                   "release_q_error": decomposition.q_error,
                                   "release_qdot_error": decomposition.qdot_error}}
        controller.pop("controller")
        if learned is not None:
            controller["learning"] = {"landing_errors": list(learned.misses),
                                      "release_q_errors": list(learned.release_errors)}
    verdict = verdict_of(landing_error, planned.margins, torques, config,
                         clearance=_clearance_of_run(arm, config, planned), contacts=rollout.contacts,
                         torque_search=planned.torque_search, joint_names=arm.joint_names,
                         clipped=clips_torque(scene))
    gripper_info = None
    if setup is not None:
        verdict = Verdict(verdict.checks + (Check("grasp", setup.needed, setup.bound, setup.unit, setup.holds,
                                                  setup.what),))
        gripper_info = setup.to_dict()
        if prediction is not None:
            gripper_info["prediction"] = prediction.to_dict() | {
                "landing_error": float(np.linalg.norm(np.asarray(prediction.landing) - landing)),
                "what": "the finger release predicted from the plan for the command sent; landing_error: its "
                        "landing against MuJoCo's"}
    release_errors = None
    if alternative is not None:
        release_errors = {alternative[0]: alternative[1], config.release.compensate: landing_error}
    if uncompensated is not None:
        assert uncompensated.landing_point is not None  # simulate raises NoLandingError otherwise
        release_errors = {True: landing_error,
                          False: float(np.linalg.norm(uncompensated.landing_point - planned_landing))}
    video = None
    if config.video is not None:
        v = config.video
        last = min(len(rollout.times), rollout.landing_index + 2)
        video = render_throw(rollout.model, rollout.times[:last], rollout.qpos[:last], v.path,
                             release_time=rollout.release_time, planned_landing=solution.landing,
                             simulated_landing=landing, overlay=summary_lines(arm.name, solution.landing, landing),
                             fps=v.fps, width=v.width, height=v.height, slowmo=v.slowmo, camera=v.camera,
                             workers=v.workers, progress=v.progress, source=source)
    return ValidationReport(
        arm=arm.name, planned=solution, trajectory=planned.trajectory, margins=planned.margins,
        within_limits=planned.within_limits, rollout=rollout, landing=landing,
        distance=float(np.linalg.norm(landing)), landing_error=landing_error, decomposition=decomposition,
        torques=torques, timings=timings, verdict=verdict, tolerance=config.tolerance,
        torque_scale=planned.torque_scale, video=video, flight=config.flight,
        vacuum_distance=float(ballistics.distance(np.array(solution.release_position),
                                                  np.array(solution.release_velocity))),
        release_angular_velocity=ball_spin, release=event, controller=jsonable(controller),
        notes=tuple(notes) + planned.notes, release_landing_errors=release_errors, plan=planned,
        scene_info=_scene_info(scene), gripper=None if gripper_info is None else jsonable(gripper_info),
        gripper_release=None if setup is None else rollout.release_state,
        weld_landing=None if weld_rollout is None else weld_rollout.landing_point, compensation=compensation)


def _retarget(arm: Arm, config: ThrowConfig, planned: ThrowPlan):
    """retarget(aim_point) -> ThrowPlan: the least-duration KTOP throw aimed at a point (the aiming
    problem of :mod:`simthrow.optimize.aim`) under the limits ``planned`` ran with (a torque-feasible
    plan's scaled ones), planned and checked; the aimer is made at the first call.

    Each call starts its local solve from the release state of the plan before it (``planned``'s
    first), the aimer's own starts only when that one misses: the aimed release then follows the aim
    point continuously. Solved afresh from the aimer's starts each time, the 6R's least-duration
    releases for aim points 0.05 mm apart came from different local optima (its fourth joint at
    -0.95 or +5.35 rad), and the gripper-released landing jumped by up to 5 mm between them; the
    first aimed plan of ``validate``'s compensation, solved afresh, was on another branch than the
    farthest plan, with a gripper miss of (+43, +21) mm against the farthest plan's (-47, -13) mm,
    and the search made no progress (47.5 mm after 16 throws on the 6R)."""
    from simthrow.optimize.aim import AimCriterion, Aimer, aimed_solution
    from simthrow.optimize.solve import problem_for

    assert config.ball is not None  # ThrowConfig always sets one
    radius = config.ball.radius
    aimers: list[Aimer] = []
    last = [np.concatenate([np.asarray(planned.solution.q, dtype=float),
                            np.asarray(planned.solution.qdot, dtype=float)])]

    def retarget(point) -> ThrowPlan:
        if not aimers:
            aimers.append(Aimer(problem_for(arm, "ktop", limits=planned.solution.limits, flight=config.flight,
                                            ball_radius=radius), seed=config.seed))
        aimer = aimers[0]
        result = aimer.aim(np.asarray(point, dtype=float), AimCriterion.DURATION, extra_guesses=(last[0],), starts=0)
        last[0] = np.asarray(result.x, dtype=float)
        solution = aimed_solution(arm.name, arm.joint_names, aimer.problem, aimer.flight, result, seed=aimer.seed)
        return plan(arm, config, solution=solution)

    return retarget


def _clearance_of_run(arm: Arm, config: ThrowConfig, planned: ThrowPlan) -> FloorClearance | None:
    """The planned trajectory's floor clearance for the arm of this run (a plan made for the same arm
    carries it; one made elsewhere, or without the floor, is measured here)."""
    if planned.clearance is not None or arm.floor is None:
        return planned.clearance
    assert config.ball is not None  # ThrowConfig always sets one
    return floor_clearance(arm, planned.trajectory, config.ball.radius)


def clips_torque(scene: ThrowScene) -> bool:
    """True when MuJoCo clips a chain joint's torque in this scene: a joint's ``actuatorfrcrange``, or
    the force range of an actuator on it with ``forcelimited`` (the shipped arms record their rated
    torques unclipped, so that a simulation measures the demand)."""
    model, chain = scene.model, scene.chain
    if any(model.jnt_actfrclimited[j] for j in chain.joint_ids):
        return True
    return any(model.actuator_forcelimited[a] for group in joint_actuators(model, chain) for a in group)


SERVO_STIFFNESS = 2.0
"""Largest ``h kv / I`` (timestep times a servo's damping over the joint's inertia) that RK4 integrates
stably; a model's own servo beyond it (Menagerie's iiwa and Gen3 wrists: 20 to 100) is simulated with
implicitfast, which treats the actuators' velocity terms implicitly, as the model's authors do."""


def _servo_scene(arm: Arm, config: ThrowConfig, scene: ThrowScene) -> tuple:
    """(scene, note): the run's scene, or, for the model's own servos too stiff for the default RK4
    (:data:`SERVO_STIFFNESS`), the same scene with implicitfast, and a note saying so."""
    control = config.controller
    drive = scene.drive
    if (control is None or config.integrator is not None or drive is None or not drive.own_servos
            or control.own_actuators is False or scene.integrator != "rk4"):
        return scene, None
    data = mujoco.MjData(scene.model)
    scene.initial_state(data)
    mujoco.mj_forward(scene.model, data)
    mass = np.zeros((scene.model.nv, scene.model.nv))
    full_mass(scene.model, data, mass)
    inertia = np.diag(mass)[scene.chain.dof_adr]
    kv = np.array([j.kv for j in drive.joints])
    worst = float(np.max(scene.timestep * kv / inertia))
    if worst <= SERVO_STIFFNESS:
        return scene, None
    stiff = scene_for(arm, config.with_(integrator="implicitfast"))
    return stiff, (f"the model's own servos are too stiff for RK4 at {scene.timestep * 1e3:g} ms (h kv / I up to "
                   f"{worst:.3g}): simulated with implicitfast, which costs accuracy in flight (docs/any_arm.md)")


def _failed(arm: Arm, config: ThrowConfig, scene: ThrowScene, planned: ThrowPlan, notes: list, timings: dict,
            reason: str, rollout: Rollout | None) -> ValidationReport:
    """The report of a throw whose simulation ended without a landing (``rollout`` up to its end) or
    failed outright (``rollout`` None): the plan, the torques (commanded, or planned by inverse
    dynamics without a rollout), and a verdict whose ``simulation`` check fails with the reason."""
    from simthrow.simulate.dynamics import InverseDynamics, trajectory_torques

    if rollout is not None and config.controller is None:
        torques = rollout_torques(arm, rollout)
    elif rollout is not None:
        torques = summarise(arm, rollout.times, rollout.joint_torque, rollout.qd)
    else:
        torques = trajectory_torques(arm, planned.trajectory, inverse=InverseDynamics(scene))
    verdict = verdict_of(math.inf, planned.margins, torques, config, clearance=_clearance_of_run(arm, config, planned),
                         contacts=None if rollout is None else rollout.contacts, failure=reason,
                         torque_search=planned.torque_search, joint_names=arm.joint_names,
                         clipped=clips_torque(scene))
    gripper_info = None
    if not config.gripper.weld:  # the hold check still says what squeeze the throw needs
        from simthrow.pipeline.gripper_release import gripper_setup

        setup = gripper_setup(scene, config.gripper, planned.trajectory)
        verdict = Verdict(verdict.checks + (Check("grasp", setup.needed, setup.bound, setup.unit, setup.holds,
                                                  setup.what),))
        gripper_info = jsonable(setup.to_dict())
    solution = planned.solution
    return ValidationReport(
        arm=arm.name, planned=solution, trajectory=planned.trajectory, margins=planned.margins,
        within_limits=planned.within_limits, rollout=rollout, landing=None, distance=math.nan,
        landing_error=math.inf, decomposition=None, torques=torques, timings=timings, verdict=verdict,
        tolerance=config.tolerance, torque_scale=planned.torque_scale, flight=config.flight,
        vacuum_distance=float(ballistics.distance(np.array(solution.release_position),
                                                  np.array(solution.release_velocity))),
        notes=tuple(notes) + planned.notes, plan=planned, scene_info=_scene_info(scene), gripper=gripper_info)


def _scene_info(scene: ThrowScene) -> dict:
    """What the report says of the scene: the simulated and the model's own options, the drive of each
    joint with its torque limit's source, the floor, and the joints held off the chain."""
    own = scene.own_options
    return {"timestep": scene.timestep, "integrator": scene.integrator,
            "model_timestep": own[0] if own else None, "model_integrator": own[1] if own else None,
            "floor": scene.floor, "held_joints": list(scene.held),
            "drive": None if scene.drive is None else scene.drive.to_dict()["joints"]}


def validate(arm: Arm, accel=None, jerk=None, *, seed: int = 0, velocity=None,
             solution: ThrowSolution | None = None, timestep: float | None = None,
             integrator: str | None = None, gains: Gains = Gains(), release_offset: int = 0,
             config: ThrowConfig | None = None) -> ValidationReport:
    """Shorthand of :func:`run`: optimise, plan, check, simulate and compare one throw of ``arm``.

    accel [rad/s^2], jerk [rad/s^3], velocity [rad/s]: scalar or per-joint limit overrides (see
    :func:`simthrow.model.limits.resolve_limits`); seed: of the multi-start KTOP solve; solution: a
    KTOP solution to validate instead of optimising one (its own limits are used); timestep [s],
    integrator, gains: of the simulation; ``config`` replaces all of these at once.
    """
    if config is None:
        config = ThrowConfig(limits=LimitOverrides(velocity=velocity, accel=accel, jerk=jerk), seed=seed,
                             timestep=timestep, integrator=integrator, gains=gains)
    planned = plan(arm, config, solution=solution) if solution is not None else None
    return run(arm, config, planned=planned, release_offset=release_offset)
