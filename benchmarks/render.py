"""Rendering speed: frames per second of simthrow.render.video.render_throw (MuJoCo off-screen rendering
through EGL, overlay, H.264 encoding) with one and with several rendering processes, against a bare
``mujoco.Renderer`` loop over the same frames in the same run.

The throw is kinematic, not simulated: the arm follows the Ruckig trajectory through its KTOP release
state (acceleration limit 10 rad/s^2), the ball rides on the end-effector site until the release and
then follows the ballistic parabola until it reaches z = 0. Rendering cost does not depend on how
the qpos was obtained.

The bare loop is what one process does with a plain ``mujoco.Renderer`` over the same model for the
same picture: the headlight, camera and far plane that render_throw uses
(simthrow.render.video.prepare_frames), the model's own off-screen buffer (``bare_fps``; and, for
comparison, ``bare_exact_buffer_fps`` with the frame-sized buffer that render_throw uses), one
renderer made before the clock starts, and per frame only the kinematics, ``update_scene`` and
``render``: no trail, markers, text or encoding, and every frame rendered, the held ones included.
render_throw's time includes everything: worker start-up, their renderers, the frame preparation
and the encoding. CPU time per frame (this process, its threads and its finished children: the
workers and ffmpeg) is printed beside each speed: on a busy machine it shows what the work costs
when the wall time does not.

    python benchmarks/render.py                      # rr arm, 320x240, 640x480, 1280x720
    python benchmarks/render.py --arm 6r --size 640x480 --json
    python benchmarks/render.py --arm 6r --size 640x480 --workers 2 --worker-lp-threads 2
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import resource
import sys
import tempfile
import time

import simthrow  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)

# isort: split
import mujoco
import numpy as np

from simthrow.flight.vacuum import G, flight_time, landing_point
from simthrow.model.arm import Arm
from simthrow.model.limits import Limits
from simthrow.model.scene import build_scene
from simthrow.render.camera import CameraView
from simthrow.render.frames import default_workers
from simthrow.render.video import prepare_frames, render_throw
from simthrow.trajectory.throw import plan_throw

from _machine import load, load_line, with_machine

RELEASE_STATES = {
    # KTOP optima with qddot_max = 10 rad/s^2 on every joint (simthrow ktop --arm NAME --accel 10).
    "rr": ([1.1204227860592875, -0.1855306477574016], [np.pi, np.pi]),
    "rrr": ([0.0, 1.1204227860592875, -0.1855306477574016], [0.0, np.pi, np.pi]),
    "6r": ([0.9073436074058756, 1.3467794723136923, -0.10508570058836196, 5.333950829640536,
            -0.2879777528740913, -0.9998705556069566],
           [np.pi, np.pi, np.pi, -np.pi, np.pi, 1.9988344470889834]),
}


def kinematic_throw(arm: Arm, q_release, qdot_release, accel: float = 10.0, dt: float = 1e-3):
    """(times (T,), qpos (T, nq), release_time, landing (x, y)) of a throw of ``arm``'s model: arm
    on its trajectory, ball on the site until release, then on the parabola down to z = 0."""
    model = build_scene(arm).model
    limits = Limits(q_min=arm.limits.q_min, q_max=arm.limits.q_max, velocity=arm.limits.velocity,
                    accel=np.full(arm.n, accel), jerk=None)
    traj = plan_throw(q_release, qdot_release, limits)
    data = mujoco.MjData(model)
    site = arm.chain.site_id
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    ball_adr = model.jnt_qposadr[model.body_jntadr[ball]]
    arm_adr = arm.chain.qpos_adr

    def site_position(q):
        data.qpos[arm_adr] = q
        mujoco.mj_kinematics(model, data)
        return np.array(data.site_xpos[site])

    t_r = traj.release_time
    h = 1e-6
    p0 = site_position(traj.sample(t_r)[0])
    v0 = (site_position(traj.sample(t_r + h)[0]) - site_position(traj.sample(t_r - h)[0])) / (2 * h)
    t_land = t_r + float(flight_time(p0, v0))
    times = np.arange(0.0, t_land + dt / 2, dt)
    q_arm = traj.sample(times)[0]
    qpos = np.tile(model.qpos0, (len(times), 1))
    qpos[:, arm_adr] = q_arm
    for k, t in enumerate(times):
        if t <= t_r:
            qpos[k, ball_adr:ball_adr + 3] = site_position(q_arm[k])
        else:
            s = t - t_r
            qpos[k, ball_adr:ball_adr + 3] = p0 + v0 * s + np.array([0.0, 0.0, -0.5 * G * s * s])
    return times, qpos, t_r, landing_point(p0, v0)


def parse_size(text: str):
    w, h = text.lower().split("x")
    return int(w), int(h)


def cpu_seconds() -> float:
    """CPU time [s] of this process and of its finished children (workers, ffmpeg), all threads."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def bare_loop(model, frames, repeat: int) -> tuple[float, float]:
    """(fastest wall time [s], its CPU time [s]) of ``repeat`` bare renders of every frame of
    ``frames``."""
    model.vis.map.zfar = frames.zfar
    camera = frames.camera.to_mjv() if isinstance(frames.camera, CameraView) else frames.camera
    data = mujoco.MjData(model)
    best, cpu = float("inf"), float("nan")
    with mujoco.Renderer(model, frames.height, frames.width) as renderer:
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = frames.shadows
        renderer.update_scene(data, camera)
        renderer.render()  # first frame: shader compilation
        for _ in range(max(1, repeat)):
            start, c0 = time.perf_counter(), cpu_seconds()
            for q in frames.qpos:
                data.qpos[:] = q
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                mujoco.mj_camlight(model, data)
                renderer.update_scene(data, camera)
                renderer.render()
            wall = time.perf_counter() - start
            if wall < best:
                best, cpu = wall, cpu_seconds() - c0
    return best, cpu


def main(argv=None) -> int:
    before = load()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arm", default="rr", choices=sorted(RELEASE_STATES))
    parser.add_argument("--size", action="append", type=parse_size, metavar="WxH",
                        help="frame size (repeatable; default 320x240, 640x480, 1280x720)")
    parser.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    parser.add_argument("--slowmo", type=float, default=1.0, help="slow-motion factor (default 1)")
    parser.add_argument("--workers", action="append", type=int, metavar="N",
                        help=f"render_throw's rendering processes (repeatable; default 1 and {default_workers()}, "
                        "all CPUs)")
    parser.add_argument("--worker-lp-threads", type=int, metavar="T",
                        help="LP_NUM_THREADS (llvmpipe's rasteriser threads) of the worker processes "
                        "(default: CPUs // workers); this process keeps its own")
    parser.add_argument("--repeat", type=int, default=3, help="renders per setting; the fastest counts (default 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    sizes = args.size or [(320, 240), (640, 480), (1280, 720)]
    worker_counts = args.workers or sorted({1, default_workers()})
    settings = [(w, "serial" if w == 1 else "processes") for w in worker_counts]
    repeat = max(1, args.repeat)

    arm = Arm.builtin(args.arm)
    times, qpos, t_release, landing = kinematic_throw(arm, *RELEASE_STATES[args.arm])
    scene = build_scene(arm).model
    options = {"release_time": t_release, "planned_landing": landing, "simulated_landing": landing,
               "overlay": [f"arm {args.arm}"], "fps": args.fps, "slowmo": args.slowmo}
    results = []
    with tempfile.TemporaryDirectory() as folder:
        # Warm-up: imports, font loading and this process's first EGL context are not measured.
        render_throw(scene, times[:2], qpos[:2], os.path.join(folder, "warmup.mp4"), width=64, height=48,
                     tail=0, workers=1)
        if args.worker_lp_threads is not None:  # read by the workers; this process's llvmpipe is set up
            os.environ["LP_NUM_THREADS"] = str(args.worker_lp_threads)
        for width, height in sizes:
            model, frames = prepare_frames(scene, times, qpos, width=width, height=height, **options)
            exact, _ = bare_loop(model, frames, repeat)
            own = copy.deepcopy(model)  # the same picture with the model's own off-screen buffer
            own.vis.global_.offwidth = max(scene.vis.global_.offwidth, width)
            own.vis.global_.offheight = max(scene.vis.global_.offheight, height)
            bare, bare_cpu = bare_loop(own, frames, repeat)
            row = {"width": width, "height": height, "frames": frames.frames,
                   "distinct_frames": len(set(frames.distinct().tolist())),
                   "offscreen_buffer": [own.vis.global_.offwidth, own.vis.global_.offheight],
                   "bare_seconds": round(bare, 3), "bare_fps": round(frames.frames / bare, 2),
                   "bare_cpu_ms_per_frame": round(1e3 * bare_cpu / frames.frames, 1),
                   "bare_exact_buffer_fps": round(frames.frames / exact, 2), "render_throw": []}
            for workers, mode in settings:
                path = os.path.join(folder, f"throw_{width}x{height}_{workers}_{mode}.mp4")
                wall, cpu = float("inf"), float("nan")
                for _ in range(repeat):
                    start, c0 = time.perf_counter(), cpu_seconds()
                    info = render_throw(scene, times, qpos, path, width=width, height=height, workers=workers,
                                        **options)
                    if time.perf_counter() - start < wall:
                        wall, cpu = time.perf_counter() - start, cpu_seconds() - c0
                row["render_throw"].append({"workers": workers, "parallel": mode, "seconds": round(wall, 3),
                                            "fps": round(info.frames / wall, 2),
                                            "speedup_vs_bare": round(bare / wall, 3),
                                            "cpu_ms_per_frame": round(1e3 * cpu / info.frames, 1),
                                            "realtime_factor": round(info.duration / wall, 3),
                                            "bytes": os.path.getsize(path)})
            results.append(row)
    report = with_machine("render", results, before, arm=args.arm, rollout_seconds=round(float(times[-1]), 3),
                          video_fps=args.fps, slowmo=args.slowmo, repeat=repeat,
                          worker_lp_threads=args.worker_lp_threads, mujoco_gl=os.environ.get("MUJOCO_GL"),
                          lp_num_threads=os.environ.get("LP_NUM_THREADS"))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"render_throw, arm {args.arm}, {times[-1]:.3f} s rollout, video {args.fps:g} frame/s, "
              f"MUJOCO_GL={report['mujoco_gl']}, mujoco {mujoco.__version__}; fastest of {repeat}")
        print(f"  {load_line(report)}")
        for r in results:
            print(f"  {r['width']:>5}x{r['height']:<5} {r['frames']:4d} frames ({r['distinct_frames']} distinct)  "
                  f"bare renderer {r['bare_fps']:6.1f} frame/s ({r['bare_exact_buffer_fps']:.1f} with a frame-sized "
                  f"buffer), {r['bare_cpu_ms_per_frame']:.0f} ms CPU per frame")
            for w in r["render_throw"]:
                print(f"      render_throw, {w['workers']} worker{'s' if w['workers'] > 1 else ' '} "
                      f"({w['parallel']:9s})  "
                      f"{w['seconds']:6.2f} s  {w['fps']:6.1f} frame/s  {w['speedup_vs_bare']:5.2f}x bare  "
                      f"({w['realtime_factor']:.2f}x real time), {w['cpu_ms_per_frame']:.0f} ms CPU per frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
