"""An arm: a compiled MJCF model, the hinge chain to its end-effector site, and its joint limits.

The MJCF file is the one source of truth. Position limits are the chain joints' ranges; the speed
limits are the model's custom numeric ``velocity_limit`` (one value per chain joint, or one for all);
a limit side file ``<model>.limits.toml`` next to the model may give (or override) per-joint
``velocity``, ``accel`` and ``jerk`` limits:

    site = "attachment_site"        # optional: the end-effector site
    [joints.shoulder_joint]
    velocity = 3.14159              # rad/s
    accel = 10.0                    # rad/s^2
    jerk = 100.0                    # rad/s^3
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from simthrow.errors import LimitError, ModelError
from simthrow.model.kinematics import SerialChain
from simthrow.model.limits import Limits

BUILTIN_ARMS = {"rr": "rr.xml", "rrr": "rrr.xml", "6r": "6r.xml"}
"""The study's arms (spec section 2), by CLI name."""

BUILTIN_SITE = "ball_site"


def mjcf_dir() -> Path:
    """Folder of the shipped MJCF models: inside the installed package, or the repository's mjcf/."""
    package = Path(__file__).resolve().parents[1]  # simthrow/
    for candidate in (package / "mjcf", package.parent / "mjcf"):
        if candidate.is_dir():
            return candidate
    raise ModelError("the shipped MJCF models were not found (reinstall simthrow)")


SCENE_PREFIX = "scene_"
"""mjcf/scene_<arm>.xml: the throwing scene of a shipped arm, for the viewer (not an arm itself)."""


def shipped_arms() -> tuple:
    """Names of the shipped arms: the study's, then the other arm files in mjcf/ (scene files aside)."""
    others = sorted(p.stem for p in mjcf_dir().glob("*.xml")
                    if p.stem not in BUILTIN_ARMS and not p.stem.startswith(SCENE_PREFIX))
    return tuple(BUILTIN_ARMS) + tuple(others)


def builtin_model_path(name: str) -> Path:
    """Path of a shipped arm model: a study arm ('rr', 'rrr', '6r') or another arm file stem in mjcf/."""
    if name in BUILTIN_ARMS:
        return mjcf_dir() / BUILTIN_ARMS[name]
    path = mjcf_dir() / f"{name}.xml"
    if path.is_file() and not name.startswith(SCENE_PREFIX):
        return path
    raise ModelError(f"unknown arm {name!r}; choose one of {', '.join(shipped_arms())} or give --model PATH")


def compile_spec(spec: mujoco.MjSpec, what: str) -> mujoco.MjModel:
    """Compile an MjSpec; a compile error becomes a one-line ModelError."""
    try:
        return spec.compile()
    except Exception as exc:  # mujoco raises ValueError with the compiler's message
        raise ModelError(f"{what} does not compile: {_one_line(exc)}") from None


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an MjSpec; a missing or malformed file becomes a one-line ModelError."""
    path = Path(path)
    if path.is_dir():
        raise ModelError(f"model {str(path)!r} is a folder; give the path of an MJCF (.xml) file")
    if not path.is_file():
        raise ModelError(f"model file {str(path)!r} does not exist")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as exc:
        raise ModelError(f"model file {str(path)!r} does not parse: {_one_line(exc)}") from None


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


SIDE_FILE_ALIASES = {"acceleration": "accel"}
"""Older side-file keys still read: ``acceleration`` is ``accel``."""


@dataclass(frozen=True)
class SideLimits:
    """Per-joint limits read from a side file; None where a joint gives none."""

    site: str | None
    velocity: dict
    accel: dict
    jerk: dict


def read_side_file(path: str | Path) -> SideLimits:
    """Read a ``.limits.toml`` (or ``.json``) limit side file."""
    path = Path(path)
    try:
        if path.suffix == ".json":
            import json

            data = json.loads(path.read_text())
        else:
            data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise LimitError(f"limit file {str(path)!r} does not exist") from None
    except Exception as exc:
        raise LimitError(f"limit file {str(path)!r} is not valid: {_one_line(exc)}") from None
    joints = data.get("joints", {})
    if not isinstance(joints, dict):
        raise LimitError(f"limit file {str(path)!r}: [joints] must be a table of joint names")
    out: dict[str, dict[str, Any]] = {"velocity": {}, "accel": {}, "jerk": {}}
    for jname, table in joints.items():
        if not isinstance(table, dict):
            raise LimitError(f"limit file {str(path)!r}: joints.{jname} must be a table")
        for key in table:
            name = SIDE_FILE_ALIASES.get(key, key)
            if name not in out:
                raise LimitError(f"limit file {str(path)!r}: joints.{jname}.{key} is not a limit "
                                 "(use velocity, accel, jerk)")
            if jname in out[name]:
                raise LimitError(f"limit file {str(path)!r}: joints.{jname} gives {name} twice")
            out[name][jname] = table[key]
    return SideLimits(data.get("site"), out["velocity"], out["accel"], out["jerk"])


def side_file_for(path: Path) -> Path | None:
    """The limit side file next to a model, if there is one: ``name.limits.toml`` or ``.json``."""
    for suffix in (".limits.toml", ".limits.json"):
        candidate = path.with_name(path.stem + suffix)
        if candidate.is_file():
            return candidate
    return None


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial hinge arm: compiled model, chain to the end-effector site, limits.

    The model is the arm as its file describes it (the shipped files hold the arm only); the scene
    a throw is simulated in, with the ball and its grip, is :func:`simthrow.model.scene.build_scene`.

    ``limits.accel``/``limits.jerk`` hold the model's own acceleration/jerk limits (from a side file),
    or None; problems that need them take them from the caller.
    """

    name: str
    model: mujoco.MjModel
    chain: SerialChain
    limits: Limits
    spec: mujoco.MjSpec | None = None
    path: Path | None = None

    def __getstate__(self) -> dict:
        """Pickle support for worker processes. An MjSpec does not pickle: an arm read from a file
        travels as that file's path (the worker parses the same file, so every number is the same);
        an edited spec as its XML (MuJoCo writes numbers with limited digits there)."""
        state = dict(self.__dict__)
        spec = state.pop("spec")
        from_file = state.pop("_spec_is_file", False) and self.path is not None
        state["spec_source"] = (None if spec is None else ("file", str(self.path)) if from_file
                                else ("xml", spec.to_xml()))
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        source = state.pop("spec_source")
        for key, value in state.items():
            object.__setattr__(self, key, value)
        spec = None
        if source is not None:
            kind, text = source
            spec = load_spec(text) if kind == "file" else mujoco.MjSpec.from_string(text)
            if kind == "file":
                object.__setattr__(self, "_spec_is_file", True)
        object.__setattr__(self, "spec", spec)

    @property
    def n(self) -> int:
        return self.chain.n

    @property
    def joint_names(self) -> tuple:
        return self.chain.joint_names

    @property
    def planar(self) -> bool:
        """True when every chain axis is along y with the chain in the x-z plane (the RR arm)."""
        st = self.chain.state(np.zeros(self.n), np.zeros(self.n))
        axes_y = np.allclose(np.abs(st.axes[0, :, 1]), 1.0, atol=1e-12)
        in_plane = np.allclose(st.anchors[0, :, 1], 0.0, atol=1e-12) and abs(st.position[0, 1]) < 1e-12
        return bool(axes_y and in_plane)

    @classmethod
    def builtin(cls, name: str) -> Arm:
        """One of the shipped arms, by name ('rr', 'rrr', '6r', or another model in mjcf/)."""
        path = builtin_model_path(name)
        site = BUILTIN_SITE if name in BUILTIN_ARMS else None
        return cls.from_file(path, site=site, name=name)

    @classmethod
    def from_file(cls, path: str | Path, site: str | None = None, name: str | None = None,
                  limits_file: str | Path | None = None) -> Arm:
        """An arm from an MJCF file; limits from the model and its side file (or ``limits_file``)."""
        path = Path(path)
        spec = load_spec(path)
        side_path = Path(limits_file) if limits_file is not None else side_file_for(path)
        side = read_side_file(side_path) if side_path is not None else None
        site = site or (side.site if side else None)
        if site is None:
            raise ModelError(f"name the end-effector site of {path.name} (--site NAME)")
        arm = cls.from_spec(spec, site, name=name or path.stem, side=side, path=path)
        object.__setattr__(arm, "_spec_is_file", True)  # pickles as its path: exactly the same spec
        return arm

    @classmethod
    def from_spec(cls, spec: mujoco.MjSpec, site: str, name: str = "arm", side: SideLimits | None = None,
                  path: Path | None = None) -> Arm:
        """An arm from an (edited) MjSpec, e.g. a design-study variant."""
        model = compile_spec(spec, f"model {name!r}")
        chain = SerialChain(model, site)
        limits = _limits_from_model(model, chain, side)
        return cls(name=name, model=model, chain=chain, limits=limits, spec=spec, path=path)


def _limits_from_model(model: mujoco.MjModel, chain: SerialChain, side: SideLimits | None) -> Limits:
    n = chain.n
    names = chain.joint_names
    for j, jname in zip(chain.joint_ids, names):
        if not model.jnt_limited[j]:
            raise LimitError(f"joint {jname!r} has no range; give it range=\"lo hi\" in the model")
    q_min = np.array([model.jnt_range[j, 0] for j in chain.joint_ids])
    q_max = np.array([model.jnt_range[j, 1] for j in chain.joint_ids])

    def numeric(key: str):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, key)
        if i < 0:
            return None
        adr, size = model.numeric_adr[i], model.numeric_size[i]
        data = np.array(model.numeric_data[adr:adr + size], dtype=float)
        if size == 1:
            return np.full(n, data[0])
        if size != n:
            raise LimitError(f"custom numeric {key!r} has {size} values; the chain has {n} joints")
        return data

    def per_joint(key: str, table: dict | None, base):
        if not table:
            return base
        unknown = sorted(set(table) - set(names))
        if unknown:
            raise LimitError(f"limit file names joints not on the chain: {', '.join(unknown)} "
                             f"(chain: {', '.join(names)})")
        values = [table.get(jn, None if base is None else base[i]) for i, jn in enumerate(names)]
        missing = [jn for jn, v in zip(names, values) if v is None]
        if missing:
            raise LimitError(f"{key} limit missing for joint(s) {', '.join(missing)}")
        return values

    # None when the model gives no speed limits: resolve_limits then asks for --velocity
    velocity = per_joint("velocity", side.velocity if side else None, numeric("velocity_limit"))
    accel = per_joint("acceleration", side.accel if side else None, numeric("acceleration_limit"))
    jerk = per_joint("jerk", side.jerk if side else None, numeric("jerk_limit"))
    return Limits(q_min=q_min, q_max=q_max, velocity=velocity, accel=accel, jerk=jerk)
