"""Writing and reading an exported throw: the whole rest -> release -> rest trajectory sampled at a
controller rate (:mod:`simthrow.export.stream`, the release on a sample).

Formats, chosen by the file's extension:

- ``.json``: ``arm``, ``joint_names``, ``rate`` [Hz], ``time`` [s], ``positions`` [rad],
  ``velocities`` [rad/s], ``accelerations`` [rad/s^2] (one list of joint values per sample),
  ``release_time`` [s], ``command_time`` [s] (release minus the gripper latency: when the open
  command goes out), ``release_index``, ``planned_landing`` [m], ``limits`` (``q_min``, ``q_max``,
  ``velocity``, ``acceleration``, ``jerk`` per joint; jerk null without a jerk limit).
- ``.csv``: header ``time``, one position column per joint (named by the joint), then
  ``<joint>_vel`` and ``<joint>_acc`` columns, then ``release`` (1 on the release sample, else 0);
  one row per controller cycle. Everything else is in a JSON sidecar ``<file>.csv.json`` (the JSON
  keys above without the sample arrays, plus ``samples`` and ``csv``, the data file's name).
- ``.yaml``/``.yml``: a ROS 2 ``trajectory_msgs/JointTrajectory``: ``joint_names`` and ``points``,
  each with ``positions``, ``velocities``, ``accelerations`` and ``time_from_start`` {``sec``,
  ``nanosec``}, for ``joint_trajectory_controller`` (e.g. ``ros2 topic pub`` or an action goal).
  Written by hand (no YAML library needed): flow lists of floats in their shortest round-trip form,
  always with a decimal point or exponent so that YAML 1.1 readers see floats. Release and command
  times are in comment lines at the top.
- ``.npz``: the JSON's arrays and values as numpy arrays (strings as unicode arrays, no pickles).

Numbers are written with Python's ``repr`` (shortest round-trip), so every format holds the same
float64 values. Files are written atomically (:func:`simthrow.io.atomic_write`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from simthrow.errors import InputError
from simthrow.export.stream import Stream, check_rate, sample_stream
from simthrow.io import atomic_write, jsonable

FORMATS = (".json", ".csv", ".yaml", ".yml", ".npz")
"""File extensions :func:`write_export` knows."""


@dataclass(frozen=True, eq=False)
class ExportedThrow:
    """A throw as a controller stream with what a robot program needs around it.

    arm: the arm's name; joint_names (n,); stream: the samples; latency [s]: the gripper latency
    the command time allows for; planned_landing (2,) [m]; limits: dict of per-joint limit lists
    (``q_min``, ``q_max``, ``velocity``, ``acceleration``, ``jerk`` or None).
    """

    arm: str
    joint_names: tuple
    stream: Stream
    latency: float
    planned_landing: np.ndarray
    limits: dict

    @property
    def release_time(self) -> float:
        return self.stream.release_time

    @property
    def command_time(self) -> float:
        return self.stream.release_time - self.latency

    def meta(self) -> dict:
        """Everything but the sample arrays."""
        s = self.stream
        return jsonable({"arm": self.arm, "joint_names": list(self.joint_names), "rate": s.rate,
                         "release_time": self.release_time, "command_time": self.command_time,
                         "release_index": int(s.release_index), "planned_landing": self.planned_landing,
                         "limits": self.limits})

    def to_dict(self) -> dict:
        s = self.stream
        m = self.meta()
        return {"arm": m["arm"], "joint_names": m["joint_names"], "rate": m["rate"], "time": s.time.tolist(),
                "positions": s.positions.tolist(), "velocities": s.velocities.tolist(),
                "accelerations": s.accelerations.tolist(), "release_time": m["release_time"],
                "command_time": m["command_time"], "release_index": m["release_index"],
                "planned_landing": m["planned_landing"], "limits": m["limits"]}


def limits_dict(limits) -> dict:
    """The limits record of an export from a :class:`simthrow.model.limits.Limits`."""
    def vec(x):
        return None if x is None else [float(v) for v in x]

    return {"q_min": vec(limits.q_min), "q_max": vec(limits.q_max), "velocity": vec(limits.velocity),
            "acceleration": vec(limits.accel), "jerk": vec(limits.jerk)}


def export_throw(arm_name: str, joint_names, trajectory, rate, planned_landing, limits,
                 latency: float = 0.0) -> ExportedThrow:
    """The throw ``trajectory`` sampled at ``rate`` [Hz] with at least ``latency`` [s] before the
    release (so the gripper command falls inside the stream)."""
    rate = check_rate(rate)
    latency = float(latency)
    if not (math.isfinite(latency) and latency >= 0):
        raise InputError(f"release latency must be finite and >= 0 [s], got {latency}")
    if len(joint_names) != trajectory.n:
        raise InputError(f"{len(joint_names)} joint names for a trajectory of {trajectory.n} joints")
    stream = sample_stream(trajectory, rate, lead=latency)
    return ExportedThrow(arm=arm_name, joint_names=tuple(joint_names), stream=stream, latency=latency,
                         planned_landing=np.asarray(planned_landing, dtype=float).reshape(2),
                         limits=limits if isinstance(limits, dict) else limits_dict(limits))


def check_path(path) -> Path:
    """An output path with a known extension in an existing folder (InputError otherwise)."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"cannot export to {str(path)!r}: unknown extension {path.suffix or '(none)'!r}; "
                         f"use one of {', '.join(FORMATS)}")
    if not path.parent.resolve().is_dir():
        raise InputError(f"cannot export to {str(path)!r}: folder {str(path.parent)!r} does not exist")
    return path


def sidecar_path(path) -> Path:
    """The JSON sidecar of a CSV export."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def write_export(export: ExportedThrow, path) -> list:
    """Write ``export`` to ``path`` in the format its extension names; returns the paths written."""
    path = check_path(path)
    ext = path.suffix.lower()
    if ext == ".json":
        atomic_write(path, json.dumps(export.to_dict(), indent=1) + "\n")
        return [path]
    if ext == ".csv":
        side = sidecar_path(path)
        meta = {**export.meta(), "samples": int(len(export.stream.time)), "csv": path.name}
        atomic_write(side, json.dumps(meta, indent=2) + "\n")
        atomic_write(path, _csv_text(export))
        return [path, side]
    if ext in (".yaml", ".yml"):
        atomic_write(path, _yaml_text(export))
        return [path]
    atomic_write(path, _npz_bytes(export))
    return [path]


def _csv_text(export: ExportedThrow) -> str:
    s = export.stream
    names = list(export.joint_names)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time"] + names + [f"{j}_vel" for j in names] + [f"{j}_acc" for j in names] + ["release"])
    for m in range(len(s.time)):
        w.writerow([repr(float(s.time[m]))] + [repr(float(x)) for x in s.positions[m]]
                   + [repr(float(x)) for x in s.velocities[m]] + [repr(float(x)) for x in s.accelerations[m]]
                   + [1 if m == s.release_index else 0])
    return buf.getvalue()


def _yaml_float(x: float) -> str:
    text = repr(float(x))
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def _yaml_list(values) -> str:
    return "[" + ", ".join(_yaml_float(v) for v in values) + "]"


def nanoseconds(index: int, rate: float) -> int:
    """Time of sample ``index`` at ``rate`` [Hz] in integer nanoseconds, rounded from the exact
    rational value (exact for rates that divide 1e9, such as 125, 500 and 1000 Hz)."""
    return round(Fraction(int(index)) * 10 ** 9 / Fraction(float(rate)))


def _yaml_text(export: ExportedThrow) -> str:
    s = export.stream
    lines = [f"# trajectory_msgs/JointTrajectory: throw of arm {export.arm!r} exported by simthrow",
             f"# rate {s.rate!r} Hz; release at sample {s.release_index} (time_from_start {export.release_time!r} s);",
             f"# gripper open command at {export.command_time!r} s (latency {export.latency!r} s);",
             f"# planned landing {_yaml_list(export.planned_landing)} m",
             "joint_names: [" + ", ".join(json.dumps(j) for j in export.joint_names) + "]",
             "points:"]
    for m in range(len(s.time)):
        ns = nanoseconds(m, s.rate)
        lines += [f"- positions: {_yaml_list(s.positions[m])}",
                  f"  velocities: {_yaml_list(s.velocities[m])}",
                  f"  accelerations: {_yaml_list(s.accelerations[m])}",
                  f"  time_from_start: {{sec: {ns // 10 ** 9}, nanosec: {ns % 10 ** 9}}}"]
    return "\n".join(lines) + "\n"


def _npz_bytes(export: ExportedThrow) -> bytes:
    s = export.stream
    lim = export.limits
    arrays: dict[str, Any] = {
              "arm": np.array(export.arm), "joint_names": np.array(export.joint_names), "rate": np.array(s.rate),
              "time": s.time, "positions": s.positions, "velocities": s.velocities,
              "accelerations": s.accelerations, "release_time": np.array(export.release_time),
              "command_time": np.array(export.command_time), "release_index": np.array(s.release_index),
              "planned_landing": export.planned_landing}
    for key, value in lim.items():
        if value is not None:
            arrays[f"limits_{key}"] = np.array(value, dtype=float)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


# --- reading back --------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class LoadedThrow:
    """An exported throw read back: arm, joint_names, rate [Hz], time (M,) [s], positions,
    velocities, accelerations (M, n), release_index, release_time [s], command_time [s] (None where
    the format does not carry it), planned_landing (2,) [m] or None."""

    arm: str | None
    joint_names: tuple
    rate: float
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    release_index: int
    release_time: float
    command_time: float | None
    planned_landing: np.ndarray | None

    def stream(self) -> Stream:
        """The samples as a :class:`Stream` whose trajectory time is the file's time shifted so that
        the release is at ``release_time``."""
        return Stream(rate=self.rate, time=self.time, offset=0.0, positions=self.positions,
                      velocities=self.velocities, accelerations=self.accelerations,
                      release_index=self.release_index)


def read_export(path) -> LoadedThrow:
    """Read a file written by :func:`write_export` (InputError if it is missing or malformed)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise InputError(f"cannot read {str(path)!r}: unknown extension; use one of {', '.join(FORMATS)}")
    if not path.is_file():
        raise InputError(f"export file {str(path)!r} does not exist")
    try:
        if ext == ".json":
            return _from_record(json.loads(path.read_text()))
        if ext == ".npz":
            with np.load(path, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
            return LoadedThrow(arm=str(d["arm"]), joint_names=tuple(str(x) for x in d["joint_names"]),
                               rate=float(d["rate"]), time=d["time"], positions=d["positions"],
                               velocities=d["velocities"], accelerations=d["accelerations"],
                               release_index=int(d["release_index"]), release_time=float(d["release_time"]),
                               command_time=float(d["command_time"]), planned_landing=d["planned_landing"])
        if ext == ".csv":
            return _read_csv(path)
        return _read_yaml(path)
    except InputError:
        raise
    except (KeyError, ValueError, TypeError, IndexError, OSError) as exc:
        raise InputError(f"export file {str(path)!r} is not a simthrow export: {exc}") from None


def _from_record(d: dict) -> LoadedThrow:
    return LoadedThrow(arm=d["arm"], joint_names=tuple(d["joint_names"]), rate=float(d["rate"]),
                       time=np.array(d["time"], dtype=float), positions=np.array(d["positions"], dtype=float),
                       velocities=np.array(d["velocities"], dtype=float),
                       accelerations=np.array(d["accelerations"], dtype=float),
                       release_index=int(d["release_index"]), release_time=float(d["release_time"]),
                       command_time=None if d.get("command_time") is None else float(d["command_time"]),
                       planned_landing=(None if d.get("planned_landing") is None
                                        else np.array(d["planned_landing"], dtype=float)))


def _read_csv(path: Path) -> LoadedThrow:
    rows = list(csv.reader(path.read_text().splitlines()))
    header, body = rows[0], rows[1:]
    if header[0] != "time" or header[-1] != "release" or (len(header) - 2) % 3:
        raise InputError(f"{str(path)!r}: the header must be time, joints, <joint>_vel, <joint>_acc, release")
    n = (len(header) - 2) // 3
    names = tuple(header[1:1 + n])
    data = np.array([[float(x) for x in r[:-1]] for r in body])
    release = [int(r[-1]) for r in body]
    side = sidecar_path(path)
    meta = json.loads(side.read_text()) if side.is_file() else {}
    rate = float(meta["rate"]) if "rate" in meta else 1.0 / float(data[1, 0] - data[0, 0])
    return LoadedThrow(arm=meta.get("arm"), joint_names=names, rate=rate, time=data[:, 0],
                       positions=data[:, 1:1 + n], velocities=data[:, 1 + n:1 + 2 * n],
                       accelerations=data[:, 1 + 2 * n:1 + 3 * n], release_index=release.index(1),
                       release_time=float(data[release.index(1), 0]), command_time=meta.get("command_time"),
                       planned_landing=(None if meta.get("planned_landing") is None
                                        else np.array(meta["planned_landing"])))


def _read_yaml(path: Path) -> LoadedThrow:
    """Read the YAML this module writes (its own line format; not a general YAML parser)."""
    names, pos, vel, acc, stamp = None, [], [], [], []
    meta: dict[str, Any] = {}
    for line in path.read_text().splitlines():
        text = line.strip()
        if text.startswith("# rate"):
            parts = text.split()
            meta["rate"] = float(parts[2])
            meta["release_index"] = int(parts[7])
        elif text.startswith("# gripper open command at"):
            meta["command_time"] = float(text.split()[5])
        elif text.startswith("# planned landing"):
            meta["planned_landing"] = json.loads(text.split("landing", 1)[1].rsplit("m", 1)[0])
        elif text.startswith("# trajectory_msgs"):
            meta["arm"] = text.split("arm ", 1)[1].split(" exported")[0].strip("'\"")
        elif text.startswith("joint_names:"):
            names = tuple(json.loads(text.split(":", 1)[1]))
        elif text.startswith("- positions:"):
            pos.append(json.loads(text.split(":", 1)[1]))
        elif text.startswith("velocities:"):
            vel.append(json.loads(text.split(":", 1)[1]))
        elif text.startswith("accelerations:"):
            acc.append(json.loads(text.split(":", 1)[1]))
        elif text.startswith("time_from_start:"):
            sec = re.search(r"\bsec:\s*(\d+)", text)
            nsec = re.search(r"\bnanosec:\s*(\d+)", text)
            if sec is None or nsec is None:
                raise InputError(f"{str(path)!r}: a time_from_start line without sec and nanosec")
            stamp.append(10 ** 9 * int(sec.group(1)) + int(nsec.group(1)))
    if names is None or not pos:
        raise InputError(f"{str(path)!r} has no joint_names or points")
    time = np.array(stamp, dtype=float) / 1e9
    rate = meta.get("rate") or 1.0 / float(time[1] - time[0])
    k = int(meta.get("release_index", 0))
    return LoadedThrow(arm=meta.get("arm"), joint_names=names, rate=float(rate), time=time,
                       positions=np.array(pos, dtype=float), velocities=np.array(vel, dtype=float),
                       accelerations=np.array(acc, dtype=float), release_index=k, release_time=float(time[k]),
                       command_time=meta.get("command_time"),
                       planned_landing=(None if meta.get("planned_landing") is None
                                        else np.array(meta["planned_landing"])))
