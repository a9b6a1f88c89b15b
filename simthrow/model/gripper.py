"""Grippers that hold the ball at the tool: a catalogue of parallel two-finger grippers, the fingers
and an open cup built into a scene with the MjSpec API, and whether a cup can hold a planned throw.

The catalogue and where each number comes from
-----------------------------------------------
- ``robotiq-2f85``: Robotiq, "2F-85 & 2F-140 Instruction Manual", section 6 "Specifications",
  table 6-1 (technical specifications of the 2F-85): stroke 85 mm, closing speed 20-150 mm/s, grip
  force 20-235 N. The speed is taken as the rate at which the gap between the pads changes (the
  manual's stroke is the gap, so its speed is read the same way).
- ``franka-hand``: Franka Emika, "Panda datasheet" (2018), section "Hand": stroke (travel) 80 mm,
  speed 50 mm/s per finger (a gap rate of 100 mm/s), grasping force 70 N continuous and 140 N
  maximum. The catalogue uses the continuous force.

Not in the datasheets, and stated here as model choices: the latency from the open command to the
start of the motion (0 by default; spec section 8 reports tens of ms for a common gripper, give it
with ``latency=``), the ball-pad friction coefficient (1.0, a rubber pad on a dry ball), the pad
size (22 mm across, 40 mm along the approach axis, 6 mm thick), the mass of each moving finger
(0.1 kg) and the grasp's stiffness (20 kN/m per finger: pad, finger and transmission lumped into one
position servo). Each default grip force and opening speed is the datasheet's largest: a throw wants
the firmest grasp and the quickest release.

The fingers (:func:`add_fingers`)
---------------------------------
A gripper body at the tool point, oriented by ``site_frame`` (3 x 3, columns in the holder's frame:
x the finger axis, the line through both pad centres; z the approach axis, from the palm towards the
fingertips; y = z x x across the pads). Each finger is a body on a slide joint along +-x whose
coordinate q [m] is the pad face's distance outward from the ball's surface (q = 0: the face touches
the ball, q > 0: open), with one box pad. Each is driven by a MuJoCo position actuator with
``kp = servo_stiffness`` [N/m] and critical damping ``kv = 2 sqrt(kp m_finger)`` [N s/m].

The squeeze: the closed command is ``ctrl = -grip_force / kp``, a target past the ball's surface,
so that a finger at rest on the ball (q = 0) is pushed onto it with ``kp (0 - ctrl) = grip_force``.
The contact's own compliance lets the pad sink by the penetration d, and the pad force is
``grip_force - kp d`` (measured in docs/gripper.md). Opening ramps both targets outward at half the
gap speed; the pad force then falls linearly, ``N(t) = grip_force - kp (open_speed / 2) (t - t_s)``
from the motion start t_s, and reaches zero when the target passes q = 0, exactly at
``t_s + 2 grip_force / (kp open_speed)`` whatever the contact compliance (at N = 0 the penetration
is zero too).

The ball-pad contact is an explicit contact pair per pad (so the ball collides with the pads and
nothing else, and the pads with nothing but the ball; the pair ignores contype/conaffinity, which
stay 0 on the pads) with ``condim = 4``: sliding friction ``friction`` in the face plane and
torsional friction about the contact normal. The torsional term is what turns the ball with a hand
that rotates about the finger axis (a planar throw whose fingers close across the throwing plane):
MuJoCo's point contacts cannot transmit a torque about the line through both contact points
without it (condim 3), and the ball would keep its orientation while the hand turns. Rolling
friction (condim 6) is left out: a ball pinched between two pads cannot roll on both without
slipping on one, so there is no rolling to resist. The torsional coefficient is the friction
coefficient times a contact-patch radius of 3 mm. Contacts use the elliptic friction cone and
``impratio`` 10 and the noslip solver (:data:`CONTACT_OPTIONS`), and the friction rows get the
largest velocity feedback that stays stable, ``b = 2 / h`` (:func:`friction_solref`; h the
fingers' sub-step while they hold the ball, :data:`RELEASE_SUBSTEPS`). MuJoCo's
constraints act on accelerations ``J qacc`` and leave out ``Jdot qvel``, and a friction row has no
position term to make up for it: under a load that comes from the hand's velocity (the centripetal
acceleration a_c of a turning arm) a held ball creeps at ``a_c / b`` (0.28 mm/s at 9 m/s^2 with a
1 ms step and its 62.5 us sub-step; measured, docs/gripper.md). A load from joint accelerations or
gravity does not creep.

The cup (:func:`add_cup`)
-------------------------
A base plate under the ball and a ring of boxes around it, on a cup body at the tool point whose
+z axis (the cup's axis, from the base to the opening) is given in the holder's frame; the ball
touches the base and the ring's walls rise to ``depth`` above the base with a radial clearance.
The same explicit contact pairs (condim 3: the ball rests on the base and leaves by itself, there
is no squeeze to transmit a spin). :func:`cup_axis` picks the axis from the planned throw: the
unit vector u in the holder's frame that maximises the smallest cosine, over the wind-up, between u
and the specific force ``f = a_hand - g`` that the cup must apply to the ball per unit mass (the
force presses the ball into the base exactly while ``f . u > 0``). That is the direction in which
the ball is seated most firmly through the whole wind-up; the ball then leaves when ``f . u``
turns negative, which for a rest-release-rest throw is after the release, when the hand brakes.
An arm without a wrist cannot turn the cup to follow f: when f turns through more than a half
turn in the holder's frame no fixed axis works, and :func:`cup_holds` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from simthrow.errors import InputError, ModelError, positive_number

FINGER_CONDIM = 4
"""Contact dimension of the ball-pad pairs: sliding and torsional friction (module docstring)."""
CUP_CONDIM = 3
"""Contact dimension of the ball-cup pairs: sliding friction."""
PATCH_RADIUS = 0.003
"""[m] Contact-patch radius that turns the sliding coefficient into the torsional one."""
CONTACT_OPTIONS = {"cone": mujoco.mjtCone.mjCONE_ELLIPTIC, "impratio": 10.0, "noslip_iterations": 20}
"""Simulation options the contacts need (module docstring); they change nothing without contacts."""
CONTACT_TIMECONST_STEPS = 4
"""The ball contacts' solref time constant in timesteps (of the fingers' sub-step while they hold the
ball, :data:`RELEASE_SUBSTEPS`: 0.25 ms at the validation's 1 ms step), and proportionally stiffer
at smaller steps, so that the finger release comes close to the rigid-pad release that
:func:`simthrow.simulate.grasp.predict_finger_release` models (with a 4 ms floor it did not:
docs/gripper.md, "The pad contact")."""
FRICTION_DAMPING_STEPS = 2.0
"""The friction rows' velocity feedback b [1/s] in units of 1/timestep: b = 2 / h (module docstring)."""
CONTACT_SOLIMP = (0.995, 0.9999, 0.0001, 0.5, 2.0)
"""The cup's contact impedance. Measured on the rig at a 1 ms step (docs/gripper.md): a stiffer
impedance at small penetration (dmin 0.9995-0.9999) lets the pad go sooner after the quasi-static
instant (0.5 instead of 1.4-2 ms) but makes the friction grip chatter: a ball at rest held with 1.05
and 1.25 times the needed squeeze then slips 8-9 and 1-4 mm in 0.5 s, against none with 0.995."""
FINGER_SOLIMP = (0.0, 0.9999, 1e-6, 0.5, 2.0)
"""The finger pads' contact impedance: none at the first touch, rising to 0.9999 over 1 um of
penetration. With an impedance of 0.995 from the first touch (the cup's), a pad that lets go of a
sliding ball touches it again and again within a millisecond (1-19 times), each touch an impulse of
up to 16 N, and MuJoCo's landing jumped by up to 21 mm for a 0.025 ms change of the open command on
the 6R. Starting from zero, the contact force rises and falls with the penetration instead, and the
landing follows the command smoothly (docs/gripper.md, "The pad contact")."""
RELEASE_SUBSTEPS = 16
"""Sub-steps per simulation step while the fingers hold the ball: until the ball is
:data:`simthrow.simulate.grasp.RELEASE_WINDOW` from the tool point, the fingers' contacts are stepped
at h / 16 (62.5 us at the validation's 1 ms), with the contact parameters of that step
(:func:`contact_solref`, :func:`friction_solref`); the arm's controls stay those of the step. At
1 ms throughout, the finger landing was 13-71 mm from its value at 0.0625 ms on the study arms, and
the held ball crept 16 times as far (docs/gripper.md, "The pad contact")."""
PAD_RGBA = (0.2, 0.2, 0.25, 1.0)
CUP_RGBA = (0.8, 0.7, 0.2, 1.0)


@dataclass(frozen=True)
class GripperSpec:
    """A parallel two-finger gripper.

    name; stroke [m]: largest gap between the pads; open_speed [m/s]: rate at which the gap grows
    while opening; grip_force [N]: normal force of each pad on the ball; latency [s]: from the open
    command to the start of the motion; jitter [s]: the standard deviation of that latency from one
    throw to the next (a normal draw per throw, the latency clipped at >= 0; drawn by
    :mod:`simthrow.pipeline.gripper_robustness`, 0 by default); friction: ball-pad Coulomb coefficient; pad_width,
    pad_length, pad_thickness [m]: the pad box across, along the approach axis and along the finger
    axis; finger_mass [kg]: each moving finger; servo_stiffness [N/m]: each finger's position servo;
    speed_range, force_range: the datasheet's ranges (m/s, N), for :meth:`outside_datasheet`;
    source: where the numbers come from.
    """

    name: str
    stroke: float
    open_speed: float
    grip_force: float
    latency: float = 0.0
    friction: float = 1.0
    jitter: float = 0.0
    pad_width: float = 0.022
    pad_length: float = 0.040
    pad_thickness: float = 0.006
    finger_mass: float = 0.1
    servo_stiffness: float = 2.0e4
    speed_range: tuple = (0.0, math.inf)
    force_range: tuple = (0.0, math.inf)
    source: str = ""

    def __post_init__(self):
        for name in ("stroke", "open_speed", "grip_force", "friction", "pad_width", "pad_length",
                     "pad_thickness", "finger_mass", "servo_stiffness"):
            object.__setattr__(self, name, positive_number(getattr(self, name), f"gripper {name.replace('_', ' ')}"))
        latency = float(self.latency)
        if not (math.isfinite(latency) and latency >= 0):
            raise InputError(f"gripper latency must be finite and >= 0, got {self.latency}")
        object.__setattr__(self, "latency", latency)
        jitter = float(self.jitter)
        if not (math.isfinite(jitter) and jitter >= 0):
            raise InputError(f"gripper jitter must be finite and >= 0, got {self.jitter}")
        object.__setattr__(self, "jitter", jitter)

    def with_overrides(self, *, grip_force=None, open_speed=None, latency=None, friction=None,
                       jitter=None) -> GripperSpec:
        """This gripper with the given values replaced (None keeps the catalogue's)."""
        changes = {k: v for k, v in (("grip_force", grip_force), ("open_speed", open_speed),
                                     ("latency", latency), ("friction", friction), ("jitter", jitter))
                   if v is not None}
        return replace(self, **changes)

    @property
    def damping(self) -> float:
        """[N s/m] Each finger servo's damping: critical for the finger's mass on its stiffness."""
        return 2.0 * math.sqrt(self.servo_stiffness * self.finger_mass)

    @property
    def squeeze_offset(self) -> float:
        """[m] How far past the ball's surface the closed command puts each finger's target."""
        return self.grip_force / self.servo_stiffness

    def loosening_time(self) -> float:
        """[s] From the start of the motion until the pad force reaches zero: the target recedes at
        half the gap speed from -grip_force/kp to 0."""
        return self.squeeze_offset / (0.5 * self.open_speed)

    def pad_force(self, t_since_command):
        """Quasi-static pad normal force [N] at times [s] after the open command (module docstring)."""
        tau = np.asarray(t_since_command, dtype=float) - self.latency
        return np.clip(self.grip_force - self.servo_stiffness * 0.5 * self.open_speed * np.maximum(tau, 0.0),
                       0.0, None)

    def outside_datasheet(self) -> list:
        """One line per value outside the datasheet's range (empty when all are inside)."""
        out = []
        lo, hi = self.speed_range
        if not lo <= self.open_speed <= hi:
            out.append(f"open speed {self.open_speed:g} m/s is outside {self.name}'s {lo:g}-{hi:g} m/s")
        lo, hi = self.force_range
        if not lo <= self.grip_force <= hi:
            out.append(f"grip force {self.grip_force:g} N is outside {self.name}'s {lo:g}-{hi:g} N")
        return out

    def to_dict(self) -> dict:
        return {"name": self.name, "stroke": self.stroke, "open_speed": self.open_speed,
                "grip_force": self.grip_force, "latency": self.latency, "jitter": self.jitter,
                "friction": self.friction, "pad": [self.pad_thickness, self.pad_width, self.pad_length],
                "finger_mass": self.finger_mass, "servo_stiffness": self.servo_stiffness}


GRIPPERS = {
    "robotiq-2f85": GripperSpec(
        name="robotiq-2f85", stroke=0.085, open_speed=0.150, grip_force=235.0,
        speed_range=(0.020, 0.150), force_range=(20.0, 235.0),
        source="Robotiq, 2F-85 & 2F-140 Instruction Manual, section 6, table 6-1"),
    "franka-hand": GripperSpec(
        name="franka-hand", stroke=0.080, open_speed=0.100, grip_force=70.0,
        speed_range=(0.0, 0.100), force_range=(0.0, 140.0),
        source="Franka Emika, Panda datasheet (2018), Hand: 80 mm, 50 mm/s per finger, 70 N "
               "continuous, 140 N maximum"),
}
"""The catalogue (module docstring), by name."""


def gripper(name: str, **overrides) -> GripperSpec:
    """A catalogue gripper by name, with :meth:`GripperSpec.with_overrides` applied."""
    if name not in GRIPPERS:
        raise InputError(f"unknown gripper {name!r}; use one of {', '.join(GRIPPERS)}")
    return GRIPPERS[name].with_overrides(**overrides)


# --- building ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FingerNames:
    """Names of what :func:`add_fingers` added: the gripper body, the finger joints, the actuators,
    the pad geoms (each a pair (finger -x side, finger +x side)) and the ball geom they grip."""

    body: str
    joints: tuple
    actuators: tuple
    pads: tuple
    ball_geom: str


@dataclass(frozen=True)
class CupNames:
    """Names of what :func:`add_cup` added: the cup body, its geoms, the ball geom it holds."""

    body: str
    geoms: tuple
    ball_geom: str


def _frame_quat(frame) -> list:
    rot = np.asarray(frame, dtype=float)
    if rot.shape != (3, 3) or not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise InputError("the gripper frame must be a 3 x 3 rotation matrix (columns: finger axis, across, "
                         "approach axis)")
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    return quat.tolist()


def _holder(spec: mujoco.MjSpec, name: str):
    body = spec.body(name)
    if body is None:
        raise ModelError(f"no body named {name!r} to attach the gripper to")
    return body


def _ball_geom(spec: mujoco.MjSpec, name: str):
    geom = spec.geom(name)
    if geom is None or geom.type != mujoco.mjtGeom.mjGEOM_SPHERE:
        raise ModelError(f"no sphere geom named {name!r} for the gripper to hold")
    return geom


def contact_solref(timestep: float) -> list:
    """The ball contacts' (timeconst [s], damping ratio) at this timestep [s]: timeconst
    :data:`CONTACT_TIMECONST_STEPS` steps."""
    return [CONTACT_TIMECONST_STEPS * float(timestep), 1.0]


def friction_solref(timestep: float) -> list:
    """The ball contacts' friction rows as MuJoCo's direct (-stiffness, -damping): damping
    :data:`FRICTION_DAMPING_STEPS` / timestep [1/s] (the stiffness is not used by friction rows)."""
    return [-1.0, -FRICTION_DAMPING_STEPS / float(timestep)]


def _contact_options(spec: mujoco.MjSpec) -> None:
    spec.option.cone = CONTACT_OPTIONS["cone"]
    spec.option.impratio = max(float(spec.option.impratio), CONTACT_OPTIONS["impratio"])
    spec.option.noslip_iterations = max(int(spec.option.noslip_iterations), int(CONTACT_OPTIONS["noslip_iterations"]))


def add_fingers(spec: mujoco.MjSpec, holder_body_name: str, site_pos_in_holder, site_frame, ball_radius: float,
                gripper: GripperSpec, *, ball_geom: str = "ball", prefix: str = "gripper") -> FingerNames:
    """Add a parallel two-finger gripper holding the ball (a sphere geom ``ball_geom`` of radius
    ``ball_radius`` [m], centred on the tool point) to ``spec`` (modified in place).

    site_pos_in_holder (3,) [m]: the tool point in the holder body's frame; site_frame (3, 3): the
    gripper's axes in the holder's frame (module docstring). The ball's diameter must fit the stroke.
    Returns the names of what was added, for :class:`simthrow.simulate.grasp.FingerRelease`.
    """
    r = positive_number(ball_radius, "ball radius")
    if 2.0 * r >= gripper.stroke:
        raise InputError(f"a ball of {2e3 * r:.1f} mm does not fit {gripper.name}'s "
                         f"{gripper.stroke * 1e3:.0f} mm stroke")
    holder = _holder(spec, holder_body_name)
    ball = _ball_geom(spec, ball_geom)
    h = float(spec.option.timestep)
    _contact_options(spec)
    body = holder.add_body(name=prefix, pos=[float(x) for x in site_pos_in_holder], quat=_frame_quat(site_frame))
    half = [gripper.pad_thickness / 2, gripper.pad_width / 2, gripper.pad_length / 2]
    joints, acts, pads = [], [], []
    opening = 0.5 * gripper.stroke - r  # [m] the finger coordinate when fully open
    for side, sign in (("neg", -1.0), ("pos", 1.0)):
        finger = body.add_body(name=f"{prefix}_finger_{side}")
        joint = finger.add_joint(name=f"{prefix}_slide_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                 axis=[sign, 0.0, 0.0], range=[-r, opening])
        joint.limited = 1  # mjLIMITED_TRUE: the fingers cannot pass the ball's centre nor open beyond the stroke
        pad = finger.add_geom(name=f"{prefix}_pad_{side}", type=mujoco.mjtGeom.mjGEOM_BOX, size=half,
                              pos=[sign * (r + half[0]), 0.0, 0.0], contype=0, conaffinity=0,
                              mass=gripper.finger_mass, rgba=list(PAD_RGBA))
        act = spec.add_actuator(name=f"{prefix}_servo_{side}", target=joint.name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=gripper.servo_stiffness, kv=gripper.damping)
        act.ctrlrange = [-gripper.squeeze_offset - r, opening]
        act.ctrllimited = 1
        pair = spec.add_pair(name=f"{prefix}_contact_{side}", geomname1=pad.name, geomname2=ball.name)
        pair.condim = FINGER_CONDIM
        mu = gripper.friction
        pair.friction = [mu, mu, mu * PATCH_RADIUS, 0.0, 0.0]
        pair.solref = contact_solref(h)
        pair.solreffriction = friction_solref(h)
        pair.solimp = list(FINGER_SOLIMP)
        joints.append(joint.name)
        acts.append(act.name)
        pads.append(pad.name)
    return FingerNames(body=prefix, joints=tuple(joints), actuators=tuple(acts), pads=tuple(pads), ball_geom=ball.name)


def add_cup(spec: mujoco.MjSpec, holder_body_name: str, site_pos_in_holder, axis_in_holder, ball_radius: float, *,
            friction: float = 0.5, depth: float | None = None, clearance: float = 0.002, walls: int = 12,
            ball_geom: str = "ball", prefix: str = "cup") -> CupNames:
    """Add an open cup holding the ball (a sphere geom ``ball_geom`` of radius ``ball_radius`` [m],
    centred on the tool point) to ``spec`` (modified in place).

    axis_in_holder (3,): the cup's axis (base to opening) in the holder's frame (:func:`cup_axis`);
    depth [m]: wall height above the base (default the ball's radius: the walls reach the ball's
    equator, so they take any sideways load while the ball is pressed into the base); clearance [m]:
    radial gap between the ball and the walls; walls: number of wall boxes in the ring.
    """
    r = positive_number(ball_radius, "ball radius")
    depth = r if depth is None else positive_number(depth, "cup depth")
    axis = np.asarray(axis_in_holder, dtype=float)
    if axis.shape != (3,) or not np.linalg.norm(axis) > 0:
        raise InputError("the cup axis must be a nonzero 3-vector")
    axis = axis / np.linalg.norm(axis)
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, axis)
    holder = _holder(spec, holder_body_name)
    ball = _ball_geom(spec, ball_geom)
    _contact_options(spec)
    h = float(spec.option.timestep)
    body = holder.add_body(name=prefix, pos=[float(x) for x in site_pos_in_holder], quat=quat.tolist())
    thick = 0.004
    ring = r + clearance + thick / 2
    geoms = [body.add_geom(name=f"{prefix}_base", type=mujoco.mjtGeom.mjGEOM_BOX,
                           size=[ring + thick / 2, ring + thick / 2, thick / 2], pos=[0.0, 0.0, -r - thick / 2],
                           contype=0, conaffinity=0, mass=0.05, rgba=list(CUP_RGBA))]
    half_width = ring * math.tan(math.pi / walls) + thick / 2
    for k in range(walls):
        phi = 2.0 * math.pi * k / walls
        wq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(wq, np.array([0.0, 0.0, 1.0]), phi)
        geoms.append(body.add_geom(name=f"{prefix}_wall_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                   size=[thick / 2, half_width, (depth + thick) / 2],
                                   pos=[ring * math.cos(phi), ring * math.sin(phi), -r - thick + (depth + thick) / 2],
                                   quat=wq.tolist(), contype=0, conaffinity=0, mass=0.005, rgba=list(CUP_RGBA)))
    for g in geoms:
        pair = spec.add_pair(name=f"{g.name}_contact", geomname1=g.name, geomname2=ball.name)
        pair.condim = CUP_CONDIM
        pair.friction = [float(friction), float(friction), 0.0, 0.0, 0.0]
        pair.solref = contact_solref(h)
        pair.solreffriction = friction_solref(h)
        pair.solimp = list(CONTACT_SOLIMP)
    return CupNames(body=prefix, geoms=tuple(g.name for g in geoms), ball_geom=ball.name)


# --- can a cup hold a throw -------------------------------------------------------------------------

@dataclass(frozen=True)
class CupFit:
    """Whether a cup fixed in the hand can hold the ball through a wind-up.

    axis (3,): the best axis in the holder's frame (:func:`cup_axis`); margin: the smallest cosine
    over the wind-up between the axis and f = a_hand - g (> 0: the ball stays pressed into the base
    all along); worst_time [s]: where that smallest cosine is; holds: margin > 0; reason: why not,
    or "".
    """

    axis: np.ndarray
    margin: float
    worst_time: float
    holds: bool
    reason: str

    def __post_init__(self):
        self.axis.setflags(write=False)


def cup_axis(specific_force_in_holder) -> tuple:
    """The unit axis u maximising min_i cos(u, f_i) over specific forces f_i (N, 3) in the holder
    frame, and that minimum: the smallest spherical cap containing the directions (a max-min
    problem solved as ``min t s.t. |u| <= 1, -f_i . u / |f_i| <= t``, by SLSQP from the mean)."""
    from scipy.optimize import minimize

    f = np.asarray(specific_force_in_holder, dtype=float)
    norms = np.linalg.norm(f, axis=1)
    d = f[norms > 0] / norms[norms > 0, None]
    mean = d.mean(axis=0)
    u0 = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-12 else d[0]
    x0 = np.concatenate([u0, [-float(np.min(d @ u0))]])
    res = minimize(lambda x: x[3], x0, jac=lambda x: np.array([0.0, 0.0, 0.0, 1.0]), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda x: x[3] + d @ x[:3],
                                 "jac": lambda x: np.hstack([d, np.ones((len(d), 1))])},
                                {"type": "ineq", "fun": lambda x: 1.0 - x[:3] @ x[:3],
                                 "jac": lambda x: np.concatenate([-2.0 * x[:3], [0.0]])}],
                   options={"maxiter": 200, "ftol": 1e-12})
    u = res.x[:3] / np.linalg.norm(res.x[:3])
    return u, float(np.min(d @ u))


def cup_holds(times, specific_force_in_holder) -> CupFit:
    """Whether a cup can hold the ball through a wind-up sampled at ``times`` (N,) [s], given the
    specific force f = a_hand - g (N, 3) [m/s^2] in the holder frame at each (the wind-up: from rest
    to the release; :func:`simthrow.simulate.grasp.hand_motion` gives it from a plan)."""
    f = np.asarray(specific_force_in_holder, dtype=float)
    t = np.asarray(times, dtype=float)
    axis, _ = cup_axis(f)
    cos = (f @ axis) / np.maximum(np.linalg.norm(f, axis=1), 1e-300)
    k = int(np.argmin(cos))
    margin = float(cos[k])
    reason = ""
    if margin <= 0:
        reason = (f"no axis fixed in the hand keeps the ball pressed into a cup through the wind-up: the "
                  f"hand's acceleration minus g turns through more than a half turn in the hand's frame "
                  f"(worst at t = {t[k]:.3f} s, {math.degrees(math.acos(max(-1.0, min(1.0, margin)))):.0f} deg from "
                  "the best axis); an arm without a wrist cannot turn the cup to follow it")
    return CupFit(axis=axis, margin=margin, worst_time=float(t[k]), holds=margin > 0, reason=reason)


# --- the choice of a throw --------------------------------------------------------------------------

MECHANISMS = ("weld", "fingers", "cup")
"""How a validation lets go of the ball: the scene's weld switched off at the planned instant (the
default), the two fingers of :func:`add_fingers` opened on a command, or the open cup of
:func:`add_cup` (a passive release)."""

DEFAULT_FINGERS = "robotiq-2f85"
"""The catalogue gripper a ``fingers`` release uses unless told otherwise."""


@dataclass(frozen=True)
class GripperChoice:
    """The release of a throw: ``mechanism`` (one of :data:`MECHANISMS`) and, for ``fingers``, the
    gripper (:class:`GripperSpec`; the catalogue's :data:`DEFAULT_FINGERS` when None). Checked on
    construction (InputError with a one-line reason)."""

    mechanism: str = "weld"
    fingers: GripperSpec | None = None

    def __post_init__(self):
        if self.mechanism not in MECHANISMS:
            raise InputError(f"unknown gripper {self.mechanism!r}; use one of {', '.join(MECHANISMS)}")
        if self.fingers is not None and not isinstance(self.fingers, GripperSpec):
            raise InputError("the fingers must be a GripperSpec")
        if self.mechanism != "fingers" and self.fingers is not None:
            raise InputError(f"a finger gripper's settings do not apply to the {self.mechanism} release")
        if self.mechanism == "fingers" and self.fingers is None:
            object.__setattr__(self, "fingers", GRIPPERS[DEFAULT_FINGERS])

    @classmethod
    def of(cls, value) -> GripperChoice:
        """A GripperChoice from itself, a mechanism name, or a GripperSpec (fingers)."""
        if isinstance(value, GripperChoice):
            return value
        if isinstance(value, GripperSpec):
            return cls("fingers", value)
        if isinstance(value, str):
            return cls(value)
        raise InputError(f"gripper must be one of {', '.join(MECHANISMS)} or a GripperSpec, got {value!r}")

    @property
    def weld(self) -> bool:
        return self.mechanism == "weld"

    def to_dict(self) -> dict:
        out: dict = {"mechanism": self.mechanism}
        if self.fingers is not None:
            out["fingers"] = self.fingers.to_dict()
        return out
