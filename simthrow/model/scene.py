"""The thrown ball in a model: find it (free body, weld "grip" to the arm), or add it to a user's arm.

A throwing scene is an arm model plus

- a ball body (default name ``ball``) whose only joint is a free joint, whose centre of mass is the
  ball centre, and whose geoms collide with nothing (contype = conaffinity = 0, no explicit pair);
- a weld equality (default name ``grip``) between the ball and the link that carries the chain's
  end-effector site, holding the ball centre exactly on the site;
- a motor actuator (force = gain * ctrl, on the joint itself) on every chain joint.

:func:`find_ball` checks all of this on a compiled model and returns the numbers a rollout needs
(:class:`BallScene`); :func:`add_ball` builds such a scene from a user's MjSpec with the MjSpec API.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.errors import ModelError
from simthrow.model.kinematics import SerialChain

BALL_BODY = "ball"
"""Default name of the ball body."""
BALL_JOINT = "ball_joint"
"""Name :func:`add_ball` gives the ball's free joint."""
GRIP = "grip"
"""Default name of the weld equality that holds the ball until the release."""

GRIP_TIMECONST_STEPS = 4
"""The grip's solref time constant in timesteps (at least 4 ms): 4 ms at the shipped models' 1 ms. At
2 timesteps (MuJoCo's lower bound) RK4 does not resolve the weld's own dynamics and the ball's
velocity at step boundaries carries a spurious ~0.1 mm/s; see docs/validation.md."""
GRIP_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
"""Weld impedance of the grip: MuJoCo's largest (the default 0.9 lets the ball sag and lag the site
by tens of micrometres and about 1 mm/s at the release)."""


def grip_solref(timestep: float) -> tuple:
    """The grip's (timeconst [s], damping ratio) for a model with this timestep [s]."""
    return (max(0.004, GRIP_TIMECONST_STEPS * float(timestep)), 1.0)


_CENTRE_TOL = 1e-6  # [m] largest distance between the ball centre and the end-effector site


@dataclass(frozen=True)
class BallScene:
    """Where the ball and its grip live in a compiled model.

    body_id, joint_id: the ball body and its free joint; qpos_adr (7 values: position [m], then
    quaternion) and dof_adr (6 values: linear velocity [m/s] in the world frame, then angular
    velocity [rad/s] in the ball frame) of that joint; geom_ids: the ball's geoms; weld_id: the grip
    equality; holder_id: the arm body the grip welds the ball to; mass [kg]; inertia [kg m^2]:
    principal moments, in the frame ``inertia_quat`` relative to the ball frame; com [m]: centre of
    mass in the ball frame; rel_pos [m], rel_quat: the ball frame in the holder frame when the grip
    holds exactly (the weld's relative pose).
    """

    body_id: int
    joint_id: int
    qpos_adr: int
    dof_adr: int
    geom_ids: tuple
    weld_id: int
    holder_id: int
    mass: float
    inertia: np.ndarray
    inertia_quat: np.ndarray
    com: np.ndarray
    rel_pos: np.ndarray
    rel_quat: np.ndarray

    def held_pose(self, data: mujoco.MjData) -> tuple:
        """World position (3,) and quaternion (4,) of the ball frame that the grip holds, from the
        holder's pose in ``data`` (``xpos``/``xquat`` must be current)."""
        pos = data.xpos[self.holder_id] + data.xmat[self.holder_id].reshape(3, 3) @ self.rel_pos
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, data.xquat[self.holder_id], self.rel_quat)
        return pos, quat

    def centre_in_holder(self) -> np.ndarray:
        """The ball centre (centre of mass) in the holder frame when held [m], shape (3,)."""
        return self.rel_pos + _quat_to_mat(self.rel_quat) @ self.com


def _quat_to_mat(quat) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _name(model, objtype, i) -> str:
    return mujoco.mj_id2name(model, objtype, i) or f"#{i}"


def find_ball(model: mujoco.MjModel, chain: SerialChain, *, body: str = BALL_BODY,
              weld: str = GRIP) -> BallScene:
    """Check that ``model`` is a throwing scene for ``chain`` (see the module docstring) and locate
    the ball, its free joint and its grip. Raises ModelError saying what is missing or wrong."""
    hint = "simthrow.model.scene.add_ball adds a ball and its grip to an arm's MjSpec"
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if ball < 0:
        raise ModelError(f"the model has no ball body named {body!r} ({hint})")
    jadr, jnum = int(model.body_jntadr[ball]), int(model.body_jntnum[ball])
    if jnum != 1 or model.jnt_type[jadr] != mujoco.mjtJoint.mjJNT_FREE:
        raise ModelError(f"ball body {body!r} must have exactly one joint, a free joint (it has {jnum} "
                         "joint(s)" + (", not free" if jnum == 1 else "") + ")")
    if model.body_parentid[ball] != 0:
        raise ModelError(f"ball body {body!r} must be a child of the world body, not of "
                         f"{_name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.body_parentid[ball]))!r}")
    mass = float(model.body_mass[ball])
    if not mass > 0:
        raise ModelError(f"ball body {body!r} has no mass; give its geom a mass or density")

    eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, weld)
    if eq < 0:
        names = [_name(model, mujoco.mjtObj.mjOBJ_EQUALITY, i) for i in range(model.neq)]
        raise ModelError(f"the model has no weld equality named {weld!r} holding the ball "
                         f"(equalities: {', '.join(names) or 'none'}; {hint})")
    if model.eq_type[eq] != mujoco.mjtEq.mjEQ_WELD:
        kind = mujoco.mjtEq(model.eq_type[eq]).name.removeprefix("mjEQ_").lower()
        raise ModelError(f"equality {weld!r} is a {kind} constraint; the grip must be a weld")
    if model.eq_objtype[eq] != mujoco.mjtObj.mjOBJ_BODY:
        raise ModelError(f"weld {weld!r} must connect bodies (body1=, body2=), not sites")
    b1, b2 = int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])
    if ball not in (b1, b2):
        raise ModelError(f"weld {weld!r} connects {_name(model, mujoco.mjtObj.mjOBJ_BODY, b1)!r} and "
                         f"{_name(model, mujoco.mjtObj.mjOBJ_BODY, b2)!r}, not the ball {body!r}")
    holder = b1 if b2 == ball else b2

    # The holder must move rigidly with the site: the site's body or an ancestor with no joint between.
    site_body = int(model.site_bodyid[chain.site_id])
    b = site_body
    while b != holder:
        if b == 0 or model.body_jntnum[b] > 0:
            raise ModelError(f"weld {weld!r} holds the ball on body "
                             f"{_name(model, mujoco.mjtObj.mjOBJ_BODY, holder)!r}, which does not carry "
                             f"the end-effector site {chain.site!r} rigidly")
        b = int(model.body_parentid[b])

    geoms = tuple(range(int(model.body_geomadr[ball]), int(model.body_geomadr[ball]) + int(model.body_geomnum[ball])))
    _check_no_contacts(model, ball, geoms, body)

    rel_pos, rel_quat = _weld_relpose(model, eq, ball, holder)
    scene = BallScene(
        body_id=ball, joint_id=jadr, qpos_adr=int(model.jnt_qposadr[jadr]), dof_adr=int(model.jnt_dofadr[jadr]),
        geom_ids=geoms, weld_id=eq, holder_id=holder, mass=mass,
        inertia=model.body_inertia[ball].copy(), inertia_quat=model.body_iquat[ball].copy(),
        com=model.body_ipos[ball].copy(), rel_pos=rel_pos, rel_quat=rel_quat)

    # The ball centre must sit on the site: the release state is the site's.
    site_in_holder = _site_in_body(model, chain.site_id, holder)
    gap = float(np.linalg.norm(scene.centre_in_holder() - site_in_holder))
    if gap > _CENTRE_TOL:
        raise ModelError(f"the grip holds the ball centre {gap * 1e3:.3f} mm from the end-effector site "
                         f"{chain.site!r}; place the ball at the site in the reference configuration")
    return scene


def _check_no_contacts(model, ball: int, geoms: tuple, body: str) -> None:
    ct, ca = model.geom_contype, model.geom_conaffinity
    for g in geoms:
        for g2 in range(model.ngeom):
            if g2 in geoms:
                continue
            if (ct[g] & ca[g2]) or (ct[g2] & ca[g]):
                raise ModelError(f"ball geom {_name(model, mujoco.mjtObj.mjOBJ_GEOM, g)!r} can collide with geom "
                                 f"{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g2)!r}; give the ball's geoms "
                                 "contype=\"0\" conaffinity=\"0\" (the landing is the centre crossing z = 0)")
    for p in range(model.npair):
        if model.pair_geom1[p] in geoms or model.pair_geom2[p] in geoms:
            raise ModelError(f"contact pair {_name(model, mujoco.mjtObj.mjOBJ_PAIR, p)!r} involves the ball "
                             f"{body!r}; remove it")


def _kinematics0(model) -> mujoco.MjData:
    """Data with the kinematics of the reference configuration qpos0."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    return data


def _weld_relpose(model, eq: int, ball: int, holder: int) -> tuple:
    """Pose (position, quaternion) of the ball frame in the holder frame that the weld enforces.

    MuJoCo's weld data: anchor (3, a point of body2 in its frame), relpos (3), relquat (4),
    torquescale. The weld holds ``x1 + R1 relpos = x2 + R2 anchor`` and ``R2 = R1 R(relquat)``
    (the compiler fills relpos/relquat from qpos0 when the model leaves them out).
    """
    data = model.eq_data[eq]
    anchor = np.array(data[0:3], dtype=float)
    rel_pos = np.array(data[3:6], dtype=float)
    rel_quat = np.array(data[6:10], dtype=float)
    b1, b2 = int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])
    if np.linalg.norm(rel_quat) < 0.5:  # not filled in: the pose of the reference configuration
        d0 = _kinematics0(model)
        point2 = d0.xpos[b2] + d0.xmat[b2].reshape(3, 3) @ anchor
        rel_pos, rel_quat = _relative(d0.xpos[b1], d0.xquat[b1], point2, d0.xquat[b2])
    rel_quat = rel_quat / np.linalg.norm(rel_quat)
    if b2 == ball:  # ball origin in the holder (body1) frame: relpos - R(relquat) anchor
        return rel_pos - _quat_to_mat(rel_quat) @ anchor, rel_quat
    inv = np.zeros(4)  # the ball is body1: the weld gives the holder in the ball frame
    mujoco.mju_negQuat(inv, rel_quat)
    return anchor - _quat_to_mat(inv) @ rel_pos, inv


def _relative(p1, q1, p2, q2) -> tuple:
    """Pose of frame 2 in frame 1, both given in the world frame."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, q1)
    rel_quat = np.zeros(4)
    mujoco.mju_mulQuat(rel_quat, inv, q2)
    return _quat_to_mat(q1).T @ (p2 - p1), rel_quat


def _site_in_body(model, site: int, body: int) -> np.ndarray:
    """Position of a site in the frame of one of its body's ancestors (reference configuration)."""
    data = _kinematics0(model)
    rot = data.xmat[body].reshape(3, 3)
    return rot.T @ (data.site_xpos[site] - data.xpos[body])


# --- building a scene from a user's arm --------------------------------------------------------

def chain_motors(model: mujoco.MjModel, chain: SerialChain) -> list:
    """For each chain joint, the ids of the actuators that drive it directly (transmission = joint)."""
    out = []
    for j in chain.joint_ids:
        out.append([a for a in range(model.nu)
                    if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == j])
    return out


def add_ball(spec: mujoco.MjSpec, site: str, radius: float = 0.03, mass: float = 0.1) -> mujoco.MjSpec:
    """A copy of ``spec`` made into a throwing scene for the chain that ends at ``site``.

    Adds (only where missing): a free ball body ``ball`` (sphere of ``radius`` [m] and ``mass`` [kg],
    contype = conaffinity = 0) centred on the site's world position in the reference configuration
    (qpos0); a weld ``grip`` between the site's body and the ball, its relative pose taken from the
    reference configuration; and a motor (gear 1, unlimited control) named like the joint on every
    chain joint that no actuator drives. A spec that already has a body ``ball`` keeps its ball and
    grip. ``spec`` itself is not modified.
    """
    if not (np.isfinite(radius) and radius > 0):
        raise ModelError(f"ball radius must be positive, got {radius}")
    if not (np.isfinite(mass) and mass > 0):
        raise ModelError(f"ball mass must be positive, got {mass}")
    from simthrow.model.arm import compile_spec  # arm imports kinematics only; avoid a cycle at import time

    out = spec.copy()
    model = compile_spec(out, "the arm model")
    chain = SerialChain(model, site)

    for jid, motors in zip(chain.joint_ids, chain_motors(model, chain)):
        if motors:
            continue
        jname = model.joint(int(jid)).name
        if not jname:
            raise ModelError(f"chain joint #{int(jid)} has no name; name it so a motor can drive it")
        taken = {model.actuator(a).name for a in range(model.nu)}
        aname = jname if jname not in taken else f"{jname}_motor"
        act = out.add_actuator(name=aname, target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = 1.0
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.gear[:] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE

    if out.body(BALL_BODY) is None:
        holder = int(model.site_bodyid[chain.site_id])
        holder_name = model.body(holder).name
        if holder == 0:
            raise ModelError(f"site {site!r} is on the world body; put it on the arm's last link")
        if not holder_name:
            raise ModelError(f"the body that carries site {site!r} has no name; name it so the grip can weld to it")
        centre = _kinematics0(model).site_xpos[chain.site_id].copy()
        ball = out.worldbody.add_body(name=BALL_BODY, pos=centre.tolist())
        ball.add_freejoint(name=_free_name(model))
        ball.add_geom(name=BALL_BODY, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0.0, 0.0], mass=mass,
                      contype=0, conaffinity=0, rgba=[0.9, 0.1, 0.1, 1.0])
        grip = out.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                                name1=holder_name, name2=BALL_BODY, name=GRIP)
        # anchor at the ball centre, relative pose from qpos0 (zero quaternion), torque scale 1
        grip.data[:] = 0.0
        grip.data[10] = 1.0
        grip.solref[:] = grip_solref(model.opt.timestep)
        grip.solimp[:] = GRIP_SOLIMP
    return out


def with_ball(arm):
    """The arm itself if its model has a ball body and a motor on every chain joint, else the same arm
    (chain, limits) in a copy of its model completed by :func:`add_ball` (ball and grip where there
    is no ball body, motors where a chain joint has none). The user's file is never touched."""
    from simthrow.model.arm import Arm, compile_spec

    has_ball = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, BALL_BODY) >= 0
    if has_ball and all(chain_motors(arm.model, arm.chain)):
        return arm
    if arm.spec is None:
        raise ModelError(f"arm {arm.name!r} has no ball and no MjSpec to add one to")
    spec = add_ball(arm.spec, arm.chain.site)
    model = compile_spec(spec, f"model {arm.name!r} with a ball")
    chain = SerialChain(model, arm.chain.site)
    if chain.joint_names != arm.joint_names:
        raise ModelError("adding the ball changed the arm's chain")
    return Arm(name=arm.name, model=model, chain=chain, limits=arm.limits, spec=spec, path=arm.path)


def _free_name(model) -> str:
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, BALL_JOINT) < 0:
        return BALL_JOINT
    return f"{BALL_BODY}_free_joint"
