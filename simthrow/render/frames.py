"""Drawing the frames of a rendered throw, in one lane or in several that render ahead in parallel.

A :class:`FrameSet` holds everything the frames need as plain values: the camera, the far plane,
the qpos, the decorations (trail segments, ball halo, landing markers) and the clock text of every
frame. A :class:`FramePainter` owns one MuJoCo renderer (one EGL context) for the prepared model
and draws frame k: MuJoCo's scene, the decorations, then the text overlay. The serial path and
every worker run this same code on the same model, so a parallel render gives the serial render's
pixels: llvmpipe (Mesa's CPU rasteriser) and Pillow are deterministic for identical input,
whatever their thread count (tests/test_render.py compares them pixel for pixel).

Parallel rendering (:class:`FrameSource` with ``workers`` W > 1): W lanes, each with its own
renderer and EGL context, taking the distinct frames ``i, i + W, i + 2 W, ...`` (interleaved
rather than in contiguous chunks, so the frames come back in video order and every lane is busy
to the end) and drawing the text on them. The caller takes the frames in order and hands them to
the encoder, which runs in its own ffmpeg process; each lane renders ahead of it.

- The lanes are worker processes (and, with
  :data:`LOCAL_SHARE`, the calling process). They are started when the FrameSource is made,
  before the caller prepares the frames, so their start-up (Python, imports, the pickled model, an
  EGL context: about 0.5 s of CPU each) overlaps that work; each writes its finished RGB frames
  to its stdout pipe. Workers are ``python -c`` subprocesses that receive the model and the
  FrameSet on stdin: multiprocessing's ``spawn`` and ``forkserver`` would re-import the caller's
  main script in every worker (so a script without an ``if __name__ == "__main__"`` guard would
  render recursively), and ``fork`` is unsafe once the calling process owns an EGL display (after
  any earlier render): the child inherits the display without llvmpipe's threads.
- Threads of the calling process, each with its own renderer (MuJoCo's bindings release the GIL
  while they render), were tried and dropped: they share the process's llvmpipe, and in two of
  about ten full test runs on a loaded machine their frames differed from the serial render's.
  Worker processes have never differed.

Measured on 2 cores (docs/rendering.md, Speed): whole videos of the 6R throw of
benchmarks/render.py came out with two processes at 0.96 to 1.14 times the one-lane speed (threads,
before they were dropped: 0.92 to 0.94). llvmpipe already keeps both cores 1.8 busy with one
renderer, two single-threaded renderers side by side draw only 1.26 times as many frames, and each
worker costs about 0.5 s to start, which :func:`simthrow.render.video.start_frames` lets a caller
overlap with its own work (the pipeline starts the lanes before it plans and simulates).

Repeated frames: a frame whose qpos, drawn trail segments and clock text equal the previous
frame's is drawn by exactly the same calls, so its pixels are the previous frame's; it is not
rendered again but repeated. This is the hold after the landing (``tail``): a quarter of the
frames of a 1.4 s throw with the default 0.5 s hold at 30 frame/s.

Threads of llvmpipe: llvmpipe rasterises with ``LP_NUM_THREADS`` threads (default: one per CPU).
With W worker processes each gets ``max(1, cpus // W)`` threads unless the environment sets
``LP_NUM_THREADS``, so W workers do not run W x cpus rasteriser threads on the same cores; the
measurement behind this choice is in docs/rendering.md.
"""

from __future__ import annotations

import math
import os
import pickle
import queue
import struct
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from simthrow.errors import RenderError
from simthrow.render.camera import CameraView
from simthrow.render.overlay import Overlay

PLANNED_RGBA = (0.15, 0.45, 1.0, 1.0)
SIMULATED_RGBA = (1.0, 0.8, 0.05, 1.0)
TRAIL_RGBA = (0.95, 0.95, 0.95, 1.0)
TARGET_RGBA = (0.9, 0.12, 0.12, 1.0)


@dataclass(frozen=True, eq=False)
class FrameSet:
    """Everything needed to draw the frames of one video.

    width, height [pixels]; zfar: the far clipping plane (MuJoCo's vis.map.zfar, in units of the
    model's extent) that the camera needs; camera: a free camera, or a model camera's name; shadows:
    MuJoCo's shadow flag;
    qpos: (F, nq) per frame; ball: (F, 3) [m] ball centre per frame; trails: F arrays (S, 2, 3) [m]
    of the trail segments drawn in each frame; trail_width [pixels] of its lines; ball_radius [m] and ball_rgba of
    the halo sphere round the ball (None: no halo); planned, simulated: (x, y) [m] landing markers
    or None; marker_scale [m]; text_left, legend: the overlay's fixed text; clocks: F clock lines;
    target: (x, y) [m] of an aimed throw's target, drawn as a red ring of target_radius [m], or None.
    """

    width: int
    height: int
    zfar: float
    camera: CameraView | str
    shadows: bool
    qpos: np.ndarray
    ball: np.ndarray
    trails: tuple
    trail_width: float
    ball_radius: float
    ball_rgba: tuple | None
    planned: tuple | None
    simulated: tuple | None
    marker_scale: float
    text_left: tuple
    legend: tuple
    clocks: tuple
    target: tuple | None = None
    target_radius: float = 0.1

    @property
    def frames(self) -> int:
        return len(self.qpos)

    def distinct(self) -> np.ndarray:
        """Index of the frame whose pixels each frame repeats, shape (F,): k itself, or the previous
        frame's source when qpos, trail segments and clock text are the same as frame k - 1's."""
        source = np.arange(self.frames)
        for k in range(1, self.frames):
            if (self.clocks[k] == self.clocks[k - 1] and np.array_equal(self.qpos[k], self.qpos[k - 1])
                    and np.array_equal(self.trails[k], self.trails[k - 1])):
                source[k] = source[k - 1]
        return source


def trail_segments(points: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
    """Segments (S, 2, 3) [m] of the polyline through ``points`` (P, 3) that are drawn: those longer
    than a nanometre (a capsule needs a direction)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    pairs = np.stack([points[:-1], points[1:]], axis=1)
    if not len(pairs):
        return pairs.reshape(0, 2, 3)
    return pairs[np.linalg.norm(pairs[:, 1] - pairs[:, 0], axis=1) > 1e-9]


# --------------------------------------------------------------------------------------------------
# Scene decorations


def _add_geom(scene: mujoco.MjvScene, gtype, size, pos, rgba, mat=None, connector=None) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, gtype, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel() if mat is None else np.asarray(mat, float).ravel(),
                        np.asarray(rgba, np.float32))
    if connector is not None:
        mujoco.mjv_connector(geom, gtype, connector[0], np.asarray(connector[1], float),
                             np.asarray(connector[2], float))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


def _add_trail(scene, segments: np.ndarray, width: float) -> None:
    """The trail as line segments ``width`` pixels wide. Lines, not capsules: llvmpipe transforms
    and lights every vertex on the rendering thread, and the ~2000 triangles of each capsule of a
    33-segment trail (drawn twice, with the floor's reflection) cost about a third of the frame's CPU
    time (docs/rendering.md, Speed); a line costs about as little as no segment at all."""
    for a, b in segments:
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_LINE, (0, 0, 0), (0, 0, 0), TRAIL_RGBA,
                  connector=(width, a, b))


def _add_target(scene, xy, radius: float, thickness: float, segments: int = 48) -> None:
    """A red ring of ``radius`` [m] on the landing plane around the target and a dot at its centre."""
    x, y = float(xy[0]), float(xy[1])
    angles = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    ring = np.stack([x + radius * np.cos(angles), y + radius * np.sin(angles), np.full_like(angles, thickness)], axis=1)
    for a, b in zip(ring[:-1], ring[1:]):
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, (0, 0, 0), (0, 0, 0), TARGET_RGBA,
                  connector=(thickness, a, b))
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (0.15 * radius, 0.002, 0.0), (x, y, 0.002), TARGET_RGBA)


def _add_marker(scene, xy, scale: float, planned: bool) -> None:
    x, y = float(xy[0]), float(xy[1])
    if planned:  # blue cross on the plane and a tall thin pin
        rgba, arm, pin, pin_r = PLANNED_RGBA, 1.4 * scale, 3.0 * scale, 0.06 * scale
        for angle in (math.pi / 4, -math.pi / 4):
            c, s = math.cos(angle), math.sin(angle)
            mat = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (arm, 0.12 * scale, 0.004 * scale),
                      (x, y, 0.012 * scale), rgba, mat=mat)
    else:  # yellow disc on the plane and a short thick pin
        rgba, pin, pin_r = SIMULATED_RGBA, 2.0 * scale, 0.12 * scale
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (scale, 0.004 * scale, 0.0),
                  (x, y, 0.006 * scale), rgba)
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, (0, 0, 0), (0, 0, 0), rgba,
              connector=(pin_r, (x, y, 0.0), (x, y, pin)))
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (2.5 * pin_r,) * 3, (x, y, pin), rgba)


# --------------------------------------------------------------------------------------------------
# Drawing


class FramePainter:
    """Draws frames with its own MuJoCo renderer (one EGL context) for ``model`` (the prepared
    model; its far plane is set from each FrameSet); close() frees the context."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        self.model = model
        self.data = mujoco.MjData(model)
        self.renderer = mujoco.Renderer(model, height, width)
        self._frames: FrameSet | None = None

    def _use(self, frames: FrameSet) -> None:
        if frames is not self._frames:
            self._frames = frames
            self.model.vis.map.zfar = frames.zfar
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = frames.shadows
            self._camera = frames.camera.to_mjv() if isinstance(frames.camera, CameraView) else frames.camera
            self._text = Overlay(frames.width, frames.height, list(frames.text_left), list(frames.legend))

    def draw(self, frames: FrameSet, k: int) -> np.ndarray:
        """Frame k of ``frames``, (height, width, 3) uint8, text included."""
        self._use(frames)
        f, model, data = frames, self.model, self.data
        data.qpos[:] = f.qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_camlight(model, data)
        self.renderer.update_scene(data, self._camera)
        scene = self.renderer.scene
        _add_trail(scene, f.trails[k], f.trail_width)
        if f.ball_rgba is not None:
            _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (f.ball_radius,) * 3, f.ball[k], f.ball_rgba)
        if f.target is not None:
            _add_target(scene, f.target, f.target_radius, 0.25 * f.marker_scale)
        if f.planned is not None:
            _add_marker(scene, f.planned, f.marker_scale, planned=True)
        if f.simulated is not None:
            _add_marker(scene, f.simulated, f.marker_scale, planned=False)
        return self._text.draw(self.renderer.render(), f.clocks[k])

    def close(self) -> None:
        self.renderer.close()


def default_workers() -> int:
    """Rendering processes used by default: one per CPU this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


LOCAL_SHARE = False
"""With processes, whether the calling process renders one lane itself beside W - 1 workers. It
saves one worker's start-up (about 0.5 s of CPU: 4.3 s instead of 4.5 s for the 6R throw of
benchmarks/render.py at 640 x 480 with two lanes), but in two runs at load 1.4 to 1.9 it took
longer (2.6 to 2.9 s against 2.3 to 2.5 s): the calling process then renders, receives and
encodes on the same thread. Off by default."""


class FrameSource:
    """Draws the frames of a FrameSet for one prepared model: in the calling thread (workers = 1),
    or in ``workers`` lanes (worker processes), started at construction so that they start up while
    the caller prepares the frames. Use as a context manager; the lanes stop on exit."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, workers: int = 1, *,
                 local: bool = LOCAL_SHARE, origin: mujoco.MjModel | None = None):
        self.model, self.width, self.height = model, int(width), int(height)
        self.origin = origin  # the model ``model`` was prepared from (render_model), when it is known
        self.workers = max(1, int(workers))
        self.local = bool(local) or self.workers == 1
        self._painter: FramePainter | None = None
        self._procs: list[Any] = []
        self._senders: list[Any] = []
        self._used = False
        if self.workers > 1:
            self._start(self.workers - 1 if self.local else self.workers)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def frames(self, frames: FrameSet) -> Iterator[np.ndarray]:
        """The frames in order, each (height, width, 3) uint8; repeated frames are drawn once, the
        distinct ones interleaved across the workers. A FrameSource draws one FrameSet with
        workers (they exit after it); in this process, any number."""
        source = frames.distinct()
        todo = [k for k in range(frames.frames) if source[k] == k]
        if self.workers > 1:
            if self._used:
                raise RenderError("this FrameSource's workers have already drawn their frames")
            self._used = True
        lanes = self.workers  # with local processes, lane 0 is this process
        lane = {k: n % lanes for n, k in enumerate(todo)}
        offset = 1 if self.local else 0
        for p, sender in enumerate(self._senders):
            chunk = todo[p + offset::lanes]
            sender.put((b"J", pickle.dumps((frames, chunk), protocol=pickle.HIGHEST_PROTOCOL)))
            sender.put(None)  # end of input: the worker exits after its chunk
        if self.local and self._painter is None:
            self._painter = FramePainter(self.model, self.width, self.height)

        def draw(k: int) -> np.ndarray:
            if self.local and lane[k] == 0:
                try:
                    assert self._painter is not None  # made above for a local lane
                    return self._painter.draw(frames, k)
                except Exception as exc:
                    raise RenderError(_failure(exc)) from exc
            return self._receive(lane[k] - offset)

        last = None
        for k in range(frames.frames):
            if source[k] == k:
                last = draw(k)
            assert last is not None  # frame 0 is always drawn (source[0] == 0)
            yield last

    def close(self) -> None:
        if self._painter is not None:
            self._painter.close()
            self._painter = None
        for sender in self._senders:
            sender.put(None)
        for proc in self._procs:
            try:
                proc.stdout.close()  # a worker still writing frames gets a broken pipe and exits
            except OSError:
                pass
        for proc in self._procs:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for sender in self._senders:
            sender.join()
        self._procs, self._senders = [], []

    # Worker processes: ``python -c`` running :func:`_worker` (not multiprocessing, whose spawn and
    # forkserver methods re-import the caller's main script in every worker), talking through
    # stdin and stdout with messages of a tag byte, an 8-byte length and the payload.

    def _start(self, count: int) -> None:
        env = dict(os.environ)
        env.setdefault("LP_NUM_THREADS", str(max(1, default_workers() // self.workers)))
        root = str(Path(__file__).resolve().parents[2])  # the folder holding the simthrow package
        env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        command = [sys.executable, "-c", _WORKER_MAIN.format(package=str(Path(root) / "simthrow"))]
        setup = pickle.dumps((self.model, self.width, self.height), protocol=pickle.HIGHEST_PROTOCOL)
        try:
            for _ in range(count):
                proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
                self._procs.append(proc)
                # A thread writes to the worker's stdin: the pipe holds 64 kB, so writing the model
                # here would wait until the worker has started Python and reads it.
                sender = _Sender(proc.stdin)
                self._senders.append(sender)
                sender.put((b"M", setup))
        except BaseException:
            self.close()
            raise

    def _receive(self, i: int) -> np.ndarray:
        proc = self._procs[i]
        tag, payload = _read_message(proc.stdout)
        if tag == b"F":
            return np.frombuffer(payload, np.uint8).reshape(self.height, self.width, 3)
        if tag == b"E":
            raise RenderError(payload.decode(errors="replace"))
        raise RenderError(self._stopped(proc))

    @staticmethod
    def _stopped(proc) -> str:
        try:
            code = proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        return f"a rendering worker stopped unexpectedly (exit code {code})"


_WORKER_MAIN = """
import os, sys, types
os.environ.setdefault("MUJOCO_GL", "egl")
package = types.ModuleType("simthrow")
package.__path__ = [{package!r}]
sys.modules["simthrow"] = package
from simthrow.render.frames import _worker
_worker()
"""
"""A worker's program. The simthrow package is registered without running its __init__, which
imports the whole library (numba, scipy, the solvers: about 0.5 s on a quiet core, more on a
busy one); a worker needs only simthrow.render and simthrow.errors."""


class _Sender(threading.Thread):
    """Writes queued (tag, payload) messages to a worker's stdin in order; None closes it."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream = stream
        self.queue = queue.SimpleQueue()
        self.start()

    def put(self, message) -> None:
        self.queue.put(message)

    def run(self) -> None:
        try:
            while (message := self.queue.get()) is not None:
                _write_message(self.stream, *message)
        except OSError:
            pass  # the worker is gone; reading its output reports it
        finally:
            try:
                self.stream.close()
            except OSError:
                pass


def _failure(exc: BaseException) -> str:
    return " ".join(f"rendering failed: {type(exc).__name__}: {exc}".split())


_HEADER = struct.Struct("<cQ")


def _write_message(stream, tag: bytes, payload) -> None:
    stream.write(_HEADER.pack(tag, len(memoryview(payload).cast("B"))))
    stream.write(payload)
    stream.flush()


def _read_message(stream) -> tuple[bytes, bytes]:
    """(tag, payload), or (b"", b"") when the stream ends early."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return b"", b""
    tag, size = _HEADER.unpack(head)
    payload = stream.read(size)
    return (tag, payload) if len(payload) == size else (b"", b"")


def _worker() -> None:
    """A rendering worker: read the model (b"M") and then (FrameSet, frame indices) (b"J") on stdin,
    write each frame's RGB bytes (b"F") to stdout, or one error line (b"E"); then exit at once
    (os._exit: the output is flushed, and tearing down MuJoCo, EGL and Python would only delay the
    caller, which waits for its workers)."""
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything printed (MuJoCo warnings) goes to stderr, not into the frame stream
    code = 0
    try:
        tag, payload = _read_message(sys.stdin.buffer)
        if tag == b"M":
            model, width, height = pickle.loads(payload)
            painter = FramePainter(model, width, height)
            tag, payload = _read_message(sys.stdin.buffer)
            if tag == b"J":
                frames, chunk = pickle.loads(payload)
                for k in chunk:
                    _write_message(out, b"F", np.ascontiguousarray(painter.draw(frames, k)))
    except (BrokenPipeError, KeyboardInterrupt):
        code = 1  # the caller stopped reading
    except Exception as exc:
        code = 1
        try:
            _write_message(out, b"E", _failure(exc).encode())
        except OSError:
            pass
    try:
        out.close()
    except OSError:
        pass
    sys.stderr.flush()
    os._exit(code)
