"""Plot of the 6R's farthest throw of a tennis ball: the release state optimised for air flown in
vacuum and in air (predicted), and the ball MuJoCo simulates (docs/air_path.png).

    python docs/air_path.py [OUT.png]
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from simthrow.flight import VACUUM, DragFlight, ball_named  # noqa: E402
from simthrow.model.arm import Arm  # noqa: E402
from simthrow.pipeline import ThrowConfig, run  # noqa: E402


def main(out: str = "docs/air_path.png") -> None:
    flight = DragFlight(ball_named("tennis"))
    r = run(Arm.builtin("6r"), ThrowConfig(flight=flight))
    sol = r.planned
    p, v = np.array(sol.release_position), np.array(sol.release_velocity)
    horizontal = v[:2] / np.linalg.norm(v[:2])

    def along(points):
        return (points[:, :2] - p[:2]) @ horizontal, points[:, 2]

    t_air = np.linspace(0, float(flight.landing(p, v).time), 300)
    t_vac = np.linspace(0, float(VACUUM.landing(p, v).time), 300)
    k0, k1 = r.rollout.release_index, r.rollout.landing_index + 1
    sim = r.rollout.ball_position[k0:k1 + 1]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(*along(VACUUM.path(p, v, None, t_vac)),
            label=f"vacuum: lands {np.linalg.norm(VACUUM.landing(p, v).point):.3f} m from the base")
    ax.plot(*along(flight.path(p, v, None, t_air)), label=f"air, drag ODE: lands {sol.distance:.3f} m from the base")
    ax.plot(*along(sim[::20]), "k.", ms=3, label=f"air, MuJoCo (every 20 ms): lands {r.distance:.3f} m")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("horizontal distance from the release along the throw [m]")
    ax.set_ylabel("height [m]")
    ax.set_title("6R, tennis ball: the same release state in vacuum and in air")
    ax.legend()
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    main(*sys.argv[1:])
