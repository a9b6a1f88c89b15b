"""A validation's release by a gripper (docs/gripper.md, spec section 12): the scene with the fingers
or the cup chosen for a planned throw, the hold check, and a fresh release mechanism per rollout.

The gripper is placed from the plan, before the simulation:

- **fingers:** the frame of :func:`simthrow.simulate.grasp.finger_frame_from_plan` (the finger axis
  perpendicular to the hand's acceleration minus g at the release, the approach axis opposite it);
  the hold check is :func:`simthrow.simulate.grasp.grasp_check` over the wind-up (rest to the planned
  release), sampled at :data:`WIND_UP_SAMPLES` instants.
- **cup:** the axis of :func:`simthrow.model.gripper.cup_holds` (the axis fixed in the hand that is
  closest, over the wind-up, to the hand's acceleration minus g); the hold check is that a cup with
  that axis keeps the ball pressed into its base all along (positive margin).

With ``--compensate`` (:func:`gripper_throw` with a ``retarget``), two things are chosen:

- **The command time.** The open command goes out earlier than the planned release by the delay
  that :func:`simthrow.simulate.grasp.predict_finger_release` predicts for a command at the planned
  instant (:func:`command_lead`; any instant, not rounded to a step: the fingers' ramp follows it
  within the step). That aims the contact loss; the ball still leaves with the slide's speed
  difference and the slip.
- **The release state.** The throw is aimed again until the gripper-released ball lands on the
  target: a search on the aim point, in MuJoCo (each throw is one aimed KTOP solve, its trajectory
  and one rollout with the fingers). Each throw aims at the best throw's aim point minus ``scale``
  times its miss, scale 1 at first: a fixed-point iteration, which converges in 2-4 throws where the
  gripper's miss changes little with the aim point. A throw that misses by more than the best halves
  the scale, and the scale stays where it is after a throw that improves. That is for the other
  case: the finger release is only piecewise smooth in the plan. Near the ball's exit over a pad's
  edge, a change of the aim point by 0.15 mm moves the RRR's contact loss by a step and the
  gripper's miss by 19 mm (docs/gripper.md); where the target lies across such a jump, no aim point
  lands on it, and the halving walks up to the jump from the better side. The search stops when the
  miss is at most :data:`COMPENSATION_STOP`, after :data:`COMPENSATION_ITERATIONS` throws, or when
  the aim point leaves the arm's reach; the throw with the least miss is the one reported, with
  every step (:class:`CompensationStep`). The prediction alone lands 14-140 mm from MuJoCo on the
  study arms (docs/gripper.md), so it times the command but does not aim the throw.

The weld holds the ball until the motion starts (trajectory time 0, ``hold_from``), so that the
contacts take up their load at rest; from then on only the gripper holds it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from simthrow.errors import InputError
from simthrow.model.gripper import GripperChoice, cup_holds
from simthrow.model.scene import ThrowScene, with_gripper
from simthrow.simulate.grasp import (
    CupRelease,
    FingerRelease,
    finger_frame_from_plan,
    grasp_check,
    hand_motion,
    predict_finger_release,
)

WIND_UP_SAMPLES = 400
"""Instants of the wind-up (rest to the planned release) at which the hold is checked."""

HOLD_FROM = 0.0
"""[s] Trajectory time at which the scene's weld lets go and the gripper alone holds the ball."""

COMPENSATION_ITERATIONS = 16
"""Most gripper-released throws (aimed KTOP solve, trajectory, rollout) of one compensation."""

COMPENSATION_STOP = 1e-4
"""[m] The compensation stops once a gripper-released throw lands this close to the target."""


@dataclass(frozen=True, eq=False)
class GripperSetup:
    """The gripper of one validation: choice; scene (the throwing scene with the gripper added);
    names (what was added); frame (3, 3): the fingers' frame in the holder's frame, or None;
    cup_axis (3,): the cup's axis in the holder's frame, or None; holds: the hold check passed;
    needed (the squeeze [N] per pad the wind-up needs; for the cup, the margin, a cosine); bound
    (the gripper's squeeze [N]; 0 for the cup); unit; what: the check's text; detail: the check's
    numbers for the report."""

    choice: GripperChoice
    scene: ThrowScene
    names: object
    frame: np.ndarray | None
    cup_axis: np.ndarray | None
    holds: bool
    needed: float
    bound: float
    unit: str
    what: str
    detail: dict

    def to_dict(self) -> dict:
        """The report's ``gripper``: the choice, the hold check's numbers (``hold``) and where the gripper
        sits in the holder's frame (``frame_in_holder`` for the fingers, ``cup_axis_in_holder``)."""
        out = self.choice.to_dict() | {"hold": self.detail}
        if self.cup_axis is not None:
            out["cup_axis_in_holder"] = self.cup_axis
        if self.frame is not None:
            out["frame_in_holder"] = self.frame
        return out

    def mechanism(self):
        """A fresh release mechanism for one rollout of :attr:`scene` (commanded by the rollout)."""
        model = self.scene.model
        kw = dict(site=self.scene.chain.site, ball_body=model.body(self.scene.ball.body_id).name,
                  hold_from=HOLD_FROM)
        if self.choice.mechanism == "fingers":
            assert self.choice.fingers is not None
            return FingerRelease(model, self.names, self.choice.fingers, **kw)
        return CupRelease(model, self.names, **kw)


def gripper_setup(scene: ThrowScene, choice: GripperChoice, trajectory, frame=None) -> GripperSetup:
    """The gripper of ``choice`` placed for ``trajectory`` in ``scene`` (module docstring); the
    fingers in ``frame`` (3, 3) in the holder's frame when given (a gripper already mounted)."""
    model, chain = scene.model, scene.chain
    times = np.linspace(0.0, float(trajectory.release_time), WIND_UP_SAMPLES)
    gravity = np.asarray(model.opt.gravity, dtype=float)
    if choice.mechanism == "fingers":
        spec = choice.fingers
        assert spec is not None  # GripperChoice gives fingers a catalogue gripper
        frame = (finger_frame_from_plan(model, chain, trajectory, spec) if frame is None
                 else np.asarray(frame, dtype=float))
        gscene, names = with_gripper(scene, "fingers", frame=frame, gripper=spec)
        motion = hand_motion(gscene.model, gscene.chain, trajectory, times, frame)
        check = grasp_check(motion, spec, scene.ball.mass, gravity)
        what = check.reason or (
            f"squeeze per pad the wind-up needs: {check.needed_force:.2f} N at t = {check.peak_time:.3f} s "
            f"(mu = {spec.friction:g}), against {spec.name}'s {spec.grip_force:g} N")
        return GripperSetup(choice=choice, scene=gscene, names=names, frame=frame, cup_axis=None,
                            holds=check.holds, needed=check.needed_force, bound=spec.grip_force, unit="N",
                            what=what, detail=check.to_dict())
    motion = hand_motion(model, chain, trajectory, times)
    fit = cup_holds(times, motion.in_frame(motion.specific_force(gravity)))
    gscene, names = with_gripper(scene, "cup", cup_axis=fit.axis)
    what = fit.reason or (f"smallest cosine over the wind-up between the cup's axis and the hand's acceleration "
                          f"minus g: {fit.margin:.3f} at t = {fit.worst_time:.3f} s (> 0: the ball stays seated)")
    return GripperSetup(choice=choice, scene=gscene, names=names, frame=None, cup_axis=fit.axis, holds=fit.holds,
                        needed=fit.margin, bound=0.0, unit="cosine", what=what,
                        detail={"axis": fit.axis.tolist(), "margin": fit.margin, "worst_time": fit.worst_time,
                                "holds": fit.holds, "reason": fit.reason})


def planning_scene(scene: ThrowScene, choice: GripperChoice) -> ThrowScene:
    """``scene`` carrying the gripper of ``choice`` before there is a plan, for the inverse dynamics
    of a torque-feasible search: the fingers in the holder's own frame, the cup along its z axis.
    Their mass and inertia are what the motors carry; the frame the throw will choose turns them
    about the ball's centre, which changes the hand's inertia by little (the fingers on the UR5e:
    torque-feasible scale 0.315 in the holder's frame, against 0.342 without them)."""
    if choice.mechanism == "fingers":
        return with_gripper(scene, "fingers", frame=np.eye(3), gripper=choice.fingers)[0]
    return with_gripper(scene, "cup", cup_axis=np.array([0.0, 0.0, 1.0]))[0]


def predict_release(setup: GripperSetup, trajectory, command_time: float):
    """The finger release predicted from the plan for an open command at ``command_time`` [s]
    (:func:`simthrow.simulate.grasp.predict_finger_release`), or None for the cup."""
    if setup.choice.fingers is None:
        return None
    s = setup.scene
    return predict_finger_release(s.model, s.chain, trajectory, setup.choice.fingers, setup.frame, s.ball.mass,
                                  command_time, hold_from=HOLD_FROM)


def command_lead(setup: GripperSetup, trajectory) -> tuple:
    """(lead [s], prediction): how much earlier than the planned release to send the open command
    so that the predicted contact loss falls on the planned release (the predicted delay from a
    command at the planned instant), and the prediction it comes from."""
    t_r = float(trajectory.release_time)
    predicted = predict_release(setup, trajectory, t_r)
    if predicted is None:
        raise InputError("the cup lets go by itself: there is no command to send early")
    return float(predicted.contact_loss_time - t_r), predicted


@dataclass(frozen=True)
class CompensationStep:
    """One throw of a compensation: aim_point (2,) [m] the throw was aimed at; command_lead [s]: how
    early the open command went out; landing (2,) [m]: MuJoCo's landing; miss [m]: from the target;
    loss_delay [s]: from the command to the contact loss that flies; recontacts: how often the
    gripper touched the ball again after first losing it."""

    aim_point: np.ndarray
    command_lead: float
    landing: np.ndarray
    miss: float
    loss_delay: float = float("nan")
    recontacts: int = 0

    def to_dict(self) -> dict:
        return {"aim_point": [float(v) for v in self.aim_point], "command_lead": self.command_lead,
                "landing": [float(v) for v in self.landing], "miss": self.miss, "loss_delay": self.loss_delay,
                "recontacts": self.recontacts}


@dataclass(frozen=True, eq=False)
class GripperThrow:
    """The gripper-released throw of a validation: setup (its gripper), planned (the plan that ran:
    with compensation the last aimed one), rollout (with the gripper), command_time [s], prediction
    (for that command; None for the cup), steps (the compensation's throws, empty without), stopped
    (why the compensation stopped, or None), target (2,) [m]: what the landing is measured against."""

    setup: GripperSetup
    planned: Any
    rollout: Any
    command_time: float
    prediction: Any
    steps: tuple
    stopped: str | None
    target: np.ndarray

    def compensation_dict(self) -> dict | None:
        """The report's ``compensation``: what was aimed, how it converged and why it stopped."""
        if not self.steps:
            return None
        best = min(self.steps, key=lambda s: s.miss)
        return {"target": [float(v) for v in self.target], "aim_point": [float(v) for v in best.aim_point],
                "command_lead": best.command_lead, "miss": best.miss, "stopped": self.stopped,
                "steps": [s.to_dict() for s in self.steps],
                "what": "the open command sent early by the predicted delay, and the throw aimed again (a "
                        "least-duration plan continued from the throw before) at the "
                        "best throw's aim point minus its gripper-released miss (MuJoCo in the loop), the step "
                        "halved after a throw that missed by more than the best, until the miss is at most "
                        f"{COMPENSATION_STOP * 1e3:g} mm; the throw with the least miss is reported"}


def gripper_throw(scene: ThrowScene, choice: GripperChoice, planned, simulate_with: Callable, *,
                  command_offset: float = 0.0, compensate: bool = False,
                  retarget: Callable | None = None, target=None) -> GripperThrow:
    """Simulate ``planned`` (a :class:`simthrow.pipeline.throw.ThrowPlan`) released by the gripper of
    ``choice``.

    simulate_with(setup, planned, command_time) -> Rollout runs one throw; command_offset [s]: the
    command's shift from the planned release (for tests of the timing). Without ``compensate`` the
    command goes out at the planned release. With it, early by :func:`command_lead`; given also
    ``retarget(aim_point) -> ThrowPlan`` (an aimed plan; raises
    :class:`simthrow.optimize.aim.OutOfReachError` out of reach), the throw is aimed again until it
    lands on ``target`` (default: the plan's landing; module docstring). The fingers stay where the
    first throw's plan put them
    (:func:`simthrow.simulate.grasp.finger_frame_from_plan`), as a mounted gripper does: chosen
    again for each aimed plan, their axis turned by up to 30 degrees between aim points 0.1 mm apart
    on the 6R, and the landing jumped by up to 1.7 mm.
    """
    from simthrow.optimize.aim import OutOfReachError

    target = np.asarray(planned.solution.landing if target is None else target, dtype=float)
    aim = target.copy()
    steps: list[CompensationStep] = []
    best = None  # (miss, setup, planned, rollout, command time, aim point, landing - target)
    stopped = None
    scale = 1.0  # the step's fraction of the best miss: halved after a throw worse than the best
    mounted = None  # the fingers' frame, chosen from the first throw's plan and kept for the others
    for i in range(COMPENSATION_ITERATIONS if retarget is not None else 1):
        setup = gripper_setup(scene, choice, planned.trajectory, frame=mounted)
        mounted = setup.frame
        lead = command_lead(setup, planned.trajectory)[0] if compensate else 0.0
        t_c = float(planned.trajectory.release_time) + command_offset - lead
        rollout = simulate_with(setup, planned, t_c)
        landing = np.asarray(rollout.landing_point, dtype=float)
        residual = landing - target
        miss = float(np.linalg.norm(residual))
        state = rollout.release_state
        steps.append(CompensationStep(aim_point=aim.copy(), command_lead=lead, landing=landing, miss=miss,
                                      loss_delay=float(state.contact_loss_time - state.command_time),
                                      recontacts=len(rollout.recontacts)))
        if best is None or miss < best[0]:
            best = (miss, setup, planned, rollout, t_c, aim.copy(), residual)
        else:
            scale *= 0.5
        if retarget is None:
            break
        if best[0] <= COMPENSATION_STOP:
            stopped = f"landed within {COMPENSATION_STOP * 1e3:g} mm of the target"
            break
        if i == COMPENSATION_ITERATIONS - 1:
            stopped = f"{COMPENSATION_ITERATIONS} throws, the least miss {best[0] * 1e3:.3g} mm"
            break
        aim = best[5] - scale * best[6]
        try:
            planned = retarget(aim)
        except OutOfReachError:
            stopped = (f"the aim point ({aim[0]:.4f}, {aim[1]:.4f}) m that would make up the gripper's miss is out "
                       "of the arm's reach")
            break
    assert best is not None
    _, setup, planned, rollout, t_c = best[:5]
    prediction = predict_release(setup, planned.trajectory, t_c)
    return GripperThrow(setup=setup, planned=planned, rollout=rollout, command_time=t_c, prediction=prediction,
                        steps=tuple(steps) if retarget is not None else (), stopped=stopped, target=target)
