"""The chain's motors: which actuator drives each chain joint, with what gain, within what ranges.

simthrow drives every chain joint with one MuJoCo ``<motor>``: an actuator whose transmission is
the joint itself (``trntype`` joint), with no activation dynamics, a fixed gain and no bias, so the
joint torque is ``gear * gainprm * ctrl`` [N m]. This module is the one place that reads them:

- :func:`joint_actuators`: the actuators with a joint transmission on each chain joint (any kind);
- :func:`chain_motors`: the one motor per chain joint that the rollout drives, as :class:`ChainMotors`
  (raises ModelError when a joint has none, several, or an actuator that is not a motor);
- :func:`torque_limits`: the torque limit of each chain joint, ``gear * min(|lo|, |hi|)`` of its
  actuator's ``forcerange``. A range is recorded even when ``forcelimited="false"`` keeps MuJoCo from
  clipping the force: simulation then measures an excessive demand instead of hiding it;
- :func:`add_missing_motors`: a motor (gear 1, gain 1, unlimited control) on every chain joint of an
  MjSpec that no actuator drives, named like the joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from simthrow.errors import ModelError
from simthrow.model.kinematics import SerialChain


def joint_actuators(model: mujoco.MjModel, chain: SerialChain) -> list[list[int]]:
    """For each chain joint, the ids of the actuators that drive it directly (transmission = joint)."""
    return [[a for a in range(model.nu)
             if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == j]
            for j in chain.joint_ids]


@dataclass(frozen=True)
class ChainMotors:
    """The motor of every chain joint, arrays (n,) in chain order.

    ids: actuator ids; gear, gainprm: the transmission's gear and the fixed gain, ``gain = gear *
    gainprm`` the joint torque [N m] per unit ctrl; ctrl_lo, ctrl_hi: the control range MuJoCo clamps
    to (+-inf where it does not); force_lo, force_hi [N]: the actuator force range MuJoCo clips to
    (+-inf where it does not); ctrl_limited, force_limited: any joint clamped or clipped at all.
    """

    ids: np.ndarray
    gear: np.ndarray
    gainprm: np.ndarray
    gain: np.ndarray
    ctrl_lo: np.ndarray
    ctrl_hi: np.ndarray
    force_lo: np.ndarray
    force_hi: np.ndarray
    ctrl_limited: bool
    force_limited: bool

    def __post_init__(self):
        for name in ("ids", "gear", "gainprm", "gain", "ctrl_lo", "ctrl_hi", "force_lo", "force_hi"):
            getattr(self, name).setflags(write=False)

    def applied(self, ctrl: np.ndarray) -> np.ndarray:
        """Joint torque [N m] of the motors driven with ``ctrl``: the actuator force ``gainprm * ctrl``,
        clipped to its force range, times the gear."""
        return self.gear * np.clip(self.gainprm * ctrl, self.force_lo, self.force_hi)


def chain_motors(model: mujoco.MjModel, chain: SerialChain) -> ChainMotors:
    """The one motor on each chain joint (see the module docstring); ModelError otherwise."""
    ids: Any = []  # lists while collecting, arrays below
    gear: Any = []
    gainprm: Any = []
    for j, motors in zip(chain.joint_ids, joint_actuators(model, chain)):
        jname = model.joint(int(j)).name or f"#{int(j)}"
        if len(motors) != 1:
            what = "no actuator" if not motors else f"{len(motors)} actuators"
            raise ModelError(f"chain joint {jname!r} has {what}; it needs exactly one motor "
                             "(simthrow.model.scene.build_scene adds a motor where a joint has none)")
        a = motors[0]
        aname = model.actuator(a).name or f"#{a}"
        if (model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE
                or model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED
                or model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE):
            raise ModelError(f"actuator {aname!r} of joint {jname!r} is not a motor (force = gain * ctrl); "
                             "simthrow's torque controller needs <motor> actuators on the chain")
        if model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0] == 0.0:
            raise ModelError(f"actuator {aname!r} has zero gear or gain")
        ids.append(a)
        gear.append(float(model.actuator_gear[a, 0]))
        gainprm.append(float(model.actuator_gainprm[a, 0]))
    ids = np.array(ids, dtype=int)
    inf = np.full(len(ids), np.inf)
    clamp_ctrl = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    climited = model.actuator_ctrllimited[ids].astype(bool) & clamp_ctrl
    flimited = model.actuator_forcelimited[ids].astype(bool)
    gear, gainprm = np.array(gear), np.array(gainprm)
    return ChainMotors(ids=ids, gear=gear, gainprm=gainprm, gain=gear * gainprm,
                       ctrl_lo=np.where(climited, model.actuator_ctrlrange[ids, 0], -inf),
                       ctrl_hi=np.where(climited, model.actuator_ctrlrange[ids, 1], inf),
                       force_lo=np.where(flimited, model.actuator_forcerange[ids, 0], -inf),
                       force_hi=np.where(flimited, model.actuator_forcerange[ids, 1], inf),
                       ctrl_limited=bool(climited.any()), force_limited=bool(flimited.any()))


def torque_limits(model: mujoco.MjModel, chain: SerialChain) -> np.ndarray | None:
    """Per-chain-joint torque limits [N m], ``gear * min(|lo|, |hi|)`` of the force range of an
    actuator on the joint (inf where none has one); None when no chain joint has one."""
    limits = np.full(chain.n, np.inf)
    found = False
    for i, motors in enumerate(joint_actuators(model, chain)):
        for a in motors:
            lo, hi = model.actuator_forcerange[a]
            if hi > lo and (lo != 0 or hi != 0):
                limits[i] = abs(model.actuator_gear[a, 0]) * min(abs(lo), abs(hi))
                found = True
    return limits if found else None


def add_missing_motors(spec: mujoco.MjSpec, model: mujoco.MjModel, chain: SerialChain) -> int:
    """Add to ``spec`` (compiled as ``model``) a motor on every chain joint that no actuator drives:
    gear 1, gain 1, no control limit, named like the joint (or ``<joint>_motor`` when an actuator
    already has that name). Returns how many were added."""
    taken = {model.actuator(a).name for a in range(model.nu)}
    added = 0
    for jid, motors in zip(chain.joint_ids, joint_actuators(model, chain)):
        if motors:
            continue
        jname = model.joint(int(jid)).name
        if not jname:
            raise ModelError(f"chain joint #{int(jid)} has no name; name it so a motor can drive it")
        aname = jname if jname not in taken else f"{jname}_motor"
        taken.add(aname)
        act = spec.add_actuator(name=aname, target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = 1.0
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.gear[:] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        added += 1
    return added
