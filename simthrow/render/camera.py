"""The automatic camera of a rendered throw: a MuJoCo free camera that looks horizontally across the
throw (perpendicular to the direction from the release point to the landing point, so a throw in
any horizontal direction is seen from its side, travelling left to right), slightly from above so
markers on the landing plane show, and far enough back that every given point fits in the frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from simthrow.errors import RenderError

CAMERA_ELEVATION = -12.0
"""Elevation of the automatic camera [deg]; negative looks down, enough to see markers on z = 0."""


@dataclass(frozen=True)
class CameraView:
    """A MuJoCo free camera: lookat [m] (3,), distance [m], azimuth and elevation [deg]."""

    lookat: tuple
    distance: float
    azimuth: float
    elevation: float

    def to_mjv(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance = self.distance
        cam.azimuth = self.azimuth
        cam.elevation = self.elevation
        return cam


def _camera_axes(azimuth: float, elevation: float):
    """Forward, right and up unit vectors of a MuJoCo free camera (angles in degrees)."""
    az, el = math.radians(azimuth), math.radians(elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return forward, right, up


def throw_azimuth(direction) -> float:
    """Azimuth [deg] of a free camera looking horizontally across a throw in the horizontal
    direction (dx, dy), so the throw runs left to right in the image; +x if the direction is zero."""
    dx, dy = float(direction[0]), float(direction[1])
    if math.hypot(dx, dy) < 1e-9:
        dx, dy = 1.0, 0.0
    return math.degrees(math.atan2(dy, dx)) + 90.0


def fit_camera(points, direction, *, fovy: float = 45.0, aspect: float = 4 / 3,
               elevation: float = CAMERA_ELEVATION, margin: float = 1.08,
               top: float = 0.0, bottom: float = 0.0) -> CameraView:
    """The free camera looking across a throw in horizontal ``direction`` that frames ``points``.

    points: (N, 3) [m] that must be visible; fovy: vertical field of view [deg]; aspect: width /
    height; margin: > 1 leaves space round the points; top, bottom: fractions of the image height
    kept free of points (for text). The camera looks at the centre of the points' extent across
    and along the view, from the nearest distance at which every point is inside the frame.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(points) or not np.all(np.isfinite(points)):
        raise RenderError("cannot frame the camera: no finite points to show")
    azimuth = throw_azimuth(direction)
    forward, right, up = _camera_axes(azimuth, elevation)
    band = max(1.0 - top - bottom, 0.2)
    ty = math.tan(math.radians(fovy) / 2.0) * band / margin
    tx = math.tan(math.radians(fovy) / 2.0) * aspect / margin
    # Centre the lookat on the points' extent across the view (right, up) and in depth.
    centre = points.mean(axis=0)
    rel = points - centre
    pr, pu, pf = rel @ right, rel @ up, rel @ forward
    centre = centre + right * (pr.max() + pr.min()) / 2 + up * (pu.max() + pu.min()) / 2 \
        + forward * (pf.max() + pf.min()) / 2
    rel = points - centre
    pr, pu, pf = rel @ right, rel @ up, rel @ forward
    # A point at depth d + pf is inside the frame when |pr| <= tx (d + pf) and |pu| <= ty (d + pf).
    distance = float(max(np.max(np.abs(pr) / tx - pf), np.max(np.abs(pu) / ty - pf),
                         np.max(-pf) + 0.2, 0.5))
    # Move the content into the band between the text at the top and at the bottom.
    half_height = distance * math.tan(math.radians(fovy) / 2.0)
    centre = centre + up * (top - bottom) * half_height
    return CameraView(tuple(float(x) for x in centre), distance, azimuth, float(elevation))
