"""Rendering speed: frames per second of simthrow.render.video.render_throw (MuJoCo off-screen rendering
through EGL, overlay, H.264 encoding) at several frame sizes.

The throw is kinematic, not simulated: the arm follows the Ruckig trajectory through its KTOP release
state (acceleration limit 10 rad/s^2), the ball rides on the end-effector site until the release and
then follows the ballistic parabola until it reaches z = 0. Rendering cost does not depend on how
the qpos was obtained.

    python benchmarks/render.py                     # rr arm, 320x240, 640x480, 1280x720
    python benchmarks/render.py --arm 6r --size 640x480 --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time

import numpy as np

import simthrow  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)
import mujoco

from simthrow.model.arm import Arm
from simthrow.flight.vacuum import G, flight_time, landing_point
from simthrow.model.limits import Limits
from simthrow.model.scene import build_scene
from simthrow.render.video import render_throw
from simthrow.trajectory.throw import plan_throw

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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arm", default="rr", choices=sorted(RELEASE_STATES))
    parser.add_argument("--size", action="append", type=parse_size, metavar="WxH",
                        help="frame size (repeatable; default 320x240, 640x480, 1280x720)")
    parser.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    parser.add_argument("--slowmo", type=float, default=1.0, help="slow-motion factor (default 1)")
    parser.add_argument("--repeat", type=int, default=3, help="renders per size; the fastest counts (default 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    sizes = args.size or [(320, 240), (640, 480), (1280, 720)]

    arm = Arm.builtin(args.arm)
    times, qpos, t_release, landing = kinematic_throw(arm, *RELEASE_STATES[args.arm])
    model = build_scene(arm).model
    results = []
    with tempfile.TemporaryDirectory() as folder:
        # Warm-up: imports, font loading and the first EGL context are not part of the measurement.
        render_throw(model, times[:2], qpos[:2], os.path.join(folder, "warmup.mp4"), width=64, height=48, tail=0)
        for width, height in sizes:
            path = os.path.join(folder, f"throw_{width}x{height}.mp4")
            wall = float("inf")
            for _ in range(max(1, args.repeat)):
                start = time.perf_counter()
                info = render_throw(model, times, qpos, path, release_time=t_release, planned_landing=landing,
                                    simulated_landing=landing, overlay=[f"arm {args.arm}"], fps=args.fps,
                                    width=width, height=height, slowmo=args.slowmo)
                wall = min(wall, time.perf_counter() - start)
            results.append({"width": width, "height": height, "frames": info.frames,
                            "seconds": round(wall, 3), "fps": round(info.frames / wall, 2),
                            "video_seconds": round(info.duration, 3),
                            "realtime_factor": round(info.duration / wall, 3),
                            "bytes": os.path.getsize(path)})
    report = {"benchmark": "render", "arm": args.arm, "video_fps": args.fps, "slowmo": args.slowmo,
              "repeat": max(1, args.repeat), "load_average": [round(x, 2) for x in os.getloadavg()],
              "mujoco": mujoco.__version__, "mujoco_gl": os.environ.get("MUJOCO_GL"),
              "machine": platform.machine(), "cpus": os.cpu_count(), "results": results}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"render_throw, arm {args.arm}, {times[-1]:.3f} s rollout, video {args.fps:g} frame/s, "
              f"MUJOCO_GL={report['mujoco_gl']}, mujoco {mujoco.__version__}, {report['cpus']} CPUs, "
              f"load {report['load_average'][0]:.2f}; fastest of {report['repeat']}")
        for r in results:
            print(f"  {r['width']:>5}x{r['height']:<5} {r['frames']:4d} frames  {r['seconds']:7.2f} s  "
                  f"{r['fps']:7.1f} frame/s  ({r['realtime_factor']:.2f}x real time)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
