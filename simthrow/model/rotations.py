"""Unit quaternions (MuJoCo's order: w, x, y, z) as rotation matrices and under composition.

Thin wrappers of MuJoCo's own ``mju_quat2Mat``, ``mju_mulQuat`` and ``mju_negQuat``, so every module
that turns a model quaternion into a frame uses the same arithmetic as ``mj_kinematics`` (results
agree with MuJoCo's ``xmat`` bit for bit).
"""

from __future__ import annotations

import mujoco
import numpy as np


def quat_to_mat(quat) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (4,) (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def quat_mul(q1, q2) -> np.ndarray:
    """The quaternion (4,) of the rotation ``q1`` followed, in its own frame, by ``q2`` (q1 * q2)."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(q1, dtype=float), np.asarray(q2, dtype=float))
    return out


def quat_inverse(quat) -> np.ndarray:
    """The inverse (conjugate) (4,) of a unit quaternion."""
    out = np.zeros(4)
    mujoco.mju_negQuat(out, np.asarray(quat, dtype=float))
    return out
