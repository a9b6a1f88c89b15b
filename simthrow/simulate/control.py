"""The robot's own control interface: a stream of joint positions tracked by joint position servos
(spec section 10), instead of simthrow's model-exact computed torque.

Interface
---------
The planned trajectory is sampled at the controller rate (:func:`simthrow.export.stream.sample_stream`,
the release on a sample) and each sample is *held* until the next one arrives (``interpolation =
"hold"``, what UR's ``servoJ`` and libfranka's joint position interface receive: one set-point per
cycle), or interpolated linearly between samples (``"linear"``, what ROS 2's
joint_trajectory_controller does between trajectory points, up to its spline order). The joint servo
itself runs every simulation step (1 ms), as a robot's inner joint loop runs at least as fast as its
command stream.

Servo law (``PositionControl``, on the model's motors)
-----------------------------------------------------
    tau = Kp (q_cmd - q) + Kd (qd_cmd - qd) + g(q),  clipped to the actuators' force range

with the sample's velocity as feedforward (``velocity_feedforward``; without it the damping acts on
-qd) and gravity compensation g(q) of the arm with the ball as a known payload until the release
(``gravity_compensation``), as both vendors' controllers do. There is no acceleration feedforward:
a position interface does not take one. Gains are per joint, fixed for the throw:
``Kp_i = I_i w^2`` and ``Kd_i = 2 zeta w I_i``, with I_i the joint's own inertia (the diagonal of the
mass matrix, armature included, with the ball held) at the start pose, natural frequency w
(``ServoGains.frequency``) and damping ratio zeta. The default w = 80 rad/s (12.7 Hz) sits in the
60-100 rad/s band of a stiff industrial joint position loop. For scale: libfranka's example
programs set a joint impedance of 3000 N m/rad on the Panda's joints 1-3 (``setJointImpedance``),
which with the shoulder's inertia at the throw's start pose (about 2 kg m^2 with armature) is
w = 40 rad/s; w = 80 rad/s asks 12000-15000 N m/rad of those joints. Neither vendor publishes the
gains of its position interface, so w is a setting (``--servo-frequency``), not a vendor number.

The model's own position actuators
----------------------------------
A model whose chain actuators are all MuJoCo position servos (fixed gain kp, affine bias
``-kp q - kv qd``; Menagerie's arms are built so) is validated as it is: with
``PositionControl(own_actuators=True)`` (the default whenever the model has them) ``ctrl = q_cmd``
and the model's servo, its joint damping and its force range do the tracking; simthrow adds
nothing. For computed torque such a model's actuators are swapped for motors (gear kept, force
range kept) on a copy: :func:`with_motors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from simthrow.errors import InputError, ModelError
from simthrow.export.stream import Stream, check_rate
from simthrow.model.motors import joint_actuators

if TYPE_CHECKING:  # rollout imports this module at run time
    from simthrow.simulate.rollout import Rollout

INTERPOLATIONS = ("hold", "linear")
"""How the servo's set-point goes from one stream sample to the next."""
CORRECTIONS = ("none", "release-on-state", "learn")
"""How a position-controlled throw closes the gap the servo's lag leaves: not at all; by letting go
when the measured joints reach the release state (instead of at the planned time); or by learning a
corrected command stream from repeated runs (:func:`learn_stream`)."""


@dataclass(frozen=True)
class ServoGains:
    """Joint position servo: natural frequency [rad/s] and damping ratio of each joint with its own
    inertia (``Kp = I w^2`` [N m/rad], ``Kd = 2 zeta w I`` [N m s/rad])."""

    frequency: float = 80.0
    damping: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.frequency) and self.frequency > 0):
            raise InputError(f"servo frequency must be finite and positive [rad/s], got {self.frequency}")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise InputError(f"servo damping ratio must be finite and >= 0, got {self.damping}")


@dataclass(frozen=True)
class PositionControl:
    """A position-streaming controller: ``rate`` [Hz] of the command stream, ``interpolation`` of
    the set-point between samples, the servo ``gains`` and its feedforwards, and
    ``own_actuators``: use the model's own position actuators (None: when it has them);
    ``correction``: one of :data:`CORRECTIONS`, ``iterations``: learning runs for "learn"."""

    rate: float = 1000.0
    interpolation: str = "hold"
    gains: ServoGains = ServoGains()
    velocity_feedforward: bool = True
    gravity_compensation: bool = True
    own_actuators: bool | None = None
    correction: str = "none"
    iterations: int = 6

    def __post_init__(self):
        object.__setattr__(self, "rate", check_rate(self.rate))
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(f"unknown interpolation {self.interpolation!r}; use one of {', '.join(INTERPOLATIONS)}")
        if self.correction not in CORRECTIONS:
            raise InputError(f"unknown correction {self.correction!r}; use one of {', '.join(CORRECTIONS)}")
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 0:
            raise InputError(f"learning iterations must be an integer >= 0, got {self.iterations!r}")

    def to_dict(self) -> dict:
        return {"controller": "position", "rate": self.rate, "interpolation": self.interpolation,
                "frequency": self.gains.frequency, "damping": self.gains.damping,
                "velocity_feedforward": self.velocity_feedforward,
                "gravity_compensation": self.gravity_compensation, "correction": self.correction,
                **({"iterations": self.iterations} if self.correction == "learn" else {})}


def is_position_actuator(model: mujoco.MjModel, a: int) -> bool:
    """True for a MuJoCo position servo: force = kp ctrl - kp q - kv qd on its joint."""
    return (model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
            and model.actuator_gainprm[a, 0] > 0
            and abs(model.actuator_biasprm[a, 1] + model.actuator_gainprm[a, 0]) <= 1e-12 * model.actuator_gainprm[a, 0]
            and model.actuator_biasprm[a, 0] == 0.0)


def is_motor(model: mujoco.MjModel, a: int) -> bool:
    """True for a motor: force = gain * ctrl (no dynamics, no bias)."""
    return (model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE)


def chain_actuators(model: mujoco.MjModel, chain) -> np.ndarray:
    """The one actuator of each chain joint (ModelError if a joint has none or several)."""
    ids = []
    for jname, acts in zip(chain.joint_names, joint_actuators(model, chain)):
        if len(acts) != 1:
            raise ModelError(f"chain joint {jname!r} has {len(acts) or 'no'} actuator(s); it needs exactly one")
        ids.append(acts[0])
    return np.array(ids, dtype=int)


def has_position_actuators(model: mujoco.MjModel, chain) -> bool:
    """True when every chain joint is driven by a MuJoCo position servo."""
    try:
        ids = chain_actuators(model, chain)
    except ModelError:
        return False
    return all(is_position_actuator(model, int(a)) for a in ids)


def with_motors(arm):
    """(arm, swapped): the arm itself and () when no chain actuator needs swapping; else the same
    arm in a copy of its model whose non-motor chain actuators became motors (gear and force range
    kept, control unlimited), and the names of the actuators swapped. The user's file is not
    touched."""
    from simthrow.model.arm import Arm, compile_spec
    from simthrow.model.kinematics import SerialChain

    model = arm.model
    acts = [a for group in joint_actuators(model, arm.chain) for a in group]
    swap = [a for a in acts if not is_motor(model, a)]
    if not swap:
        return arm, ()
    if arm.spec is None:
        raise ModelError(f"arm {arm.name!r} has non-motor actuators and no MjSpec to swap them on")
    spec = arm.spec.copy()
    names = []
    for a in swap:
        name = model.actuator(a).name
        if not name:
            raise ModelError(f"actuator #{a} has no name; name it so it can be swapped for a motor")
        act = spec.actuator(name)
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[:] = 0.0
        act.gainprm[0] = 1.0
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.biasprm[:] = 0.0
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        names.append(name)
    compiled = compile_spec(spec, f"model {arm.name!r} with motors")
    chain = SerialChain(compiled, arm.chain.site)
    return Arm(name=arm.name, model=compiled, chain=chain, limits=arm.limits, spec=spec, path=arm.path), tuple(names)


class StreamServo:
    """The servo of one rollout: the stream's set-points at any simulation time and the control
    that tracks them. Built by the rollout (which owns the model, the data and the ball)."""

    def __init__(self, control: PositionControl, stream: Stream, model: mujoco.MjModel, chain, inverse,
                 torque_limit: np.ndarray):
        self.control = control
        self.stream = stream
        self.t_samples = stream.trajectory_time
        self.q_cmd = stream.positions
        self.qd_cmd = stream.velocities
        self.ids = chain_actuators(model, chain)
        own = control.own_actuators
        position_model = has_position_actuators(model, chain)
        if own is None:
            own = position_model
        if own and not position_model:
            bad = [model.actuator(int(a)).name for a in self.ids if not is_position_actuator(model, int(a))]
            raise ModelError(f"actuator(s) {', '.join(bad)} are not position servos; use the PD servo "
                             "(own_actuators False) on motors")
        if not own and not all(is_motor(model, int(a)) for a in self.ids):
            raise ModelError("the PD servo drives motors; this model's chain actuators are not motors "
                             "(simthrow.simulate.control.with_motors swaps them)")
        self.own = bool(own)
        self.inverse = inverse
        self.torque_limit = np.asarray(torque_limit, dtype=float)  # [N m] at the joint, inf where none
        self.gear = model.actuator_gear[self.ids, 0].copy()
        self.gain = self.gear * model.actuator_gainprm[self.ids, 0]
        n = chain.n
        self._zero = np.zeros(n)
        if self.own:
            self.kp = model.actuator_gainprm[self.ids, 0] * self.gear ** 2
            self.kd = -model.actuator_biasprm[self.ids, 2] * self.gear ** 2
        else:
            _, mass = inverse(stream.positions[0], np.zeros(n), np.zeros(n), held=True)
            inertia = np.diag(mass).copy()
            w, z = control.gains.frequency, control.gains.damping
            self.kp = inertia * w * w
            self.kd = 2.0 * z * w * inertia

    def setpoint(self, t: float) -> tuple:
        """Commanded (q, qd) at trajectory time t [s]."""
        ts = self.t_samples
        i = int(np.searchsorted(ts, t + 1e-9, side="right")) - 1
        i = min(max(i, 0), len(ts) - 1)
        if self.control.interpolation == "hold" or i == len(ts) - 1:
            return self.q_cmd[i], self.qd_cmd[i]
        s = (t - ts[i]) / (ts[i + 1] - ts[i])
        return ((1 - s) * self.q_cmd[i] + s * self.q_cmd[i + 1],
                (1 - s) * self.qd_cmd[i] + s * self.qd_cmd[i + 1])

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, held: bool) -> tuple:
        """(ctrl of the chain actuators, joint torque [N m] they apply) at time t and state (q, qd)."""
        q_c, qd_c = self.setpoint(t)
        if self.own:
            ctrl = q_c * self.gear  # the actuator length is gear * q
            tau = self.kp * (q_c - q) - self.kd * qd
            return ctrl, np.clip(tau, -self.torque_limit, self.torque_limit)
        v_ref = qd_c if self.control.velocity_feedforward else 0.0
        tau = self.kp * (q_c - q) + self.kd * (v_ref - qd)
        if self.control.gravity_compensation:
            tau = tau + self.inverse(q, self._zero, self._zero, held=held)[0]
        tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        return tau / self.gain, tau


def measured_at_samples(rollout, stream: Stream) -> tuple:
    """Simulated joint positions and speeds (M, n) at the stream's sample instants: the rollout's
    rows where the samples fall on its grid (a stream period that is a multiple of the timestep),
    else linearly interpolated between the two rows around each sample."""
    t = stream.trajectory_time
    times = rollout.times
    i = np.clip(np.searchsorted(times, t + 1e-9, side="right") - 1, 0, len(times) - 2)
    f = np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)[:, None]
    f = np.where(f < 1e-9, 0.0, f)
    q, qd = rollout.q, rollout.qd
    return (1 - f) * q[i] + f * q[i + 1], (1 - f) * qd[i] + f * qd[i + 1]


@dataclass(frozen=True, eq=False)
class LearnedStream:
    """A command stream corrected by iterating on the simulated tracking error (iterative learning
    control): ``stream`` the corrected commands, ``rollout`` the last rollout (with that stream),
    ``misses`` [m]: landing miss of each iteration's rollout (the first with the plain stream),
    ``release_errors`` [rad]: max |q - q_R| at the release of each."""

    stream: Stream
    rollout: Rollout
    misses: tuple
    release_errors: tuple


LEARNING_GAIN = 0.5
"""Share of the measured tracking error added to the commands per iteration: unit gain overshoots
and oscillates from one iteration to the next on the study arms, 0.5 converges steadily."""
LEARNING_SMOOTHING = 0.005
"""[s] Width of the zero-phase moving average applied to each correction, so that the learning
does not amplify the sample-to-sample (high-frequency) part of the error."""


def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Zero-phase (forward and backward) moving average of ``width`` samples along axis 0, the
    ends held."""
    if width <= 1:
        return x
    kernel = np.ones(width) / width
    pad = np.pad(x, ((width, width), (0, 0)), mode="edge")
    for _ in range(2):
        pad = np.apply_along_axis(lambda c: np.convolve(c, kernel, mode="same"), 0, pad)[::-1]
    return pad[width:-width]


def learn_stream(arm, trajectory, control: PositionControl, planned_landing, iterations: int = 6,
                 gain: float = LEARNING_GAIN, **simulate_kwargs) -> LearnedStream:
    """Correct the command stream by iterative learning: after each rollout, every sample's position
    and velocity commands are moved by ``gain`` times the tracking error measured at that sample
    (``q_ref - q``, ``qd_ref - qd``), smoothed without phase shift over ``LEARNING_SMOOTHING``.
    The servo is repeatable (the same commands give the same motion), so a robot can learn the same
    correction from a few dry runs without a ball; here simthrow learns it in simulation.
    ``iterations`` corrections are made (``iterations + 1`` rollouts)."""
    from simthrow.export.stream import sample_stream
    from simthrow.simulate.rollout import simulate

    if not (isinstance(iterations, (int, np.integer)) and iterations >= 0):
        raise InputError(f"iterations must be an integer >= 0, got {iterations!r}")
    if not (math.isfinite(gain) and 0 < gain <= 1):
        raise InputError(f"learning gain must be in (0, 1], got {gain}")
    planned_landing = np.asarray(planned_landing, dtype=float)
    ref = sample_stream(trajectory, control.rate)
    width = max(1, int(round(LEARNING_SMOOTHING * control.rate)))
    stream = ref
    misses, errors = [], []
    for it in range(int(iterations) + 1):
        rollout = simulate(arm, trajectory, controller=control, stream=stream, **simulate_kwargs)
        misses.append(float(np.linalg.norm(rollout.landing_point - planned_landing)))
        errors.append(float(np.max(np.abs(rollout.release_q - trajectory.q_release))))
        if it == iterations:
            break
        q, qd = measured_at_samples(rollout, stream)
        stream = stream.with_commands(stream.positions + gain * _smooth(ref.positions - q, width),
                                      stream.velocities + gain * _smooth(ref.velocities - qd, width))
    return LearnedStream(stream=stream, rollout=rollout, misses=tuple(misses), release_errors=tuple(errors))
