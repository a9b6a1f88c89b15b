"""Stage 1, the model: an arm from MJCF, its kinematics, its limits, and its throwing scene."""

from simthrow.model.arm import Arm
from simthrow.model.kinematics import SerialChain
from simthrow.model.limits import DEFAULT_ACCEL, DEFAULT_JERK, LimitOverrides, Limits, displacement, resolve_limits
from simthrow.model.scene import ThrowScene, build_scene

__all__ = ["Arm", "DEFAULT_ACCEL", "DEFAULT_JERK", "LimitOverrides", "Limits", "SerialChain", "ThrowScene",
           "build_scene", "displacement", "resolve_limits"]
