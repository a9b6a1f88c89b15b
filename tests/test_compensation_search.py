"""The compensation's search on the aim point (simthrow.pipeline.gripper_release.gripper_throw),
on landing maps whose answer is known in closed form: the gripper's rollout is replaced by a map
from the aim point to the landing, so the rule itself is what is tested.

- a constant gripper miss r: the second throw aims at target - r and lands on the target exactly;
- a miss that jumps across the target (rA on one side of a line, rB on the other, and neither
  side's answer on its own side): no aim point lands on the target, the least miss any aim point
  reaches is the distance from the target to the jump's image, and the halving walks up to it.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from simthrow.optimize.aim import OutOfReachError
from simthrow.pipeline import gripper_release as gr


@pytest.fixture
def fake_gripper(monkeypatch):
    """gripper_setup, command_lead and predict_release replaced: the search sees only the landings."""
    frames = []

    def setup(scene, choice, trajectory, frame=None):
        frames.append(frame)
        return SimpleNamespace(frame=("chosen from", trajectory) if frame is None else frame)

    monkeypatch.setattr(gr, "gripper_setup", setup)
    monkeypatch.setattr(gr, "command_lead", lambda setup, trajectory: (0.01, None))
    monkeypatch.setattr(gr, "predict_release", lambda setup, trajectory, t: None)
    return frames


def plan_at(point):
    """A plan whose own landing is ``point``: what retarget returns for it."""
    return SimpleNamespace(solution=SimpleNamespace(landing=np.asarray(point, dtype=float)),
                           trajectory=SimpleNamespace(release_time=0.5))


def search(landing_of, target, reach=None):
    """gripper_throw with the rollout ``landing_of(aim point)`` and the plain aimed plan."""
    def simulate_with(setup, planned, command_time):
        landing = landing_of(np.asarray(planned.solution.landing, dtype=float))
        return SimpleNamespace(landing_point=landing, recontacts=(),
                               release_state=SimpleNamespace(command_time=command_time,
                                                             contact_loss_time=command_time + 0.015))

    def retarget(point):
        if reach is not None and np.linalg.norm(point) > reach:
            raise OutOfReachError("out of reach", point, reach)
        return plan_at(point)

    return gr.gripper_throw(None, None, plan_at(target), simulate_with, compensate=True, retarget=retarget,
                            target=target)


def test_a_constant_gripper_miss_is_made_up_by_the_second_throw(fake_gripper):
    r = np.array([0.018, -0.007])
    target = np.array([3.0, 1.0])
    out = search(lambda aim: aim + r, target)
    misses = [s.miss for s in out.steps]
    assert len(out.steps) == 2 and misses[0] == pytest.approx(np.linalg.norm(r), abs=1e-15)
    assert misses[1] <= 1e-15 and "landed within" in out.stopped
    assert np.allclose(out.steps[1].aim_point, target - r, atol=1e-15)
    assert out.compensation_dict()["miss"] == misses[1]
    assert all(s.command_lead == 0.01 and s.loss_delay == pytest.approx(0.015) for s in out.steps)


def test_the_fingers_stay_where_the_first_throw_mounted_them(fake_gripper):
    """Only the first throw chooses the fingers' frame (from its plan); every later throw, an aimed
    plan of its own, gets that frame, as a gripper mounted once would."""
    r, k = np.array([0.02, 0.01]), 0.3
    target = np.array([2.0, 0.0])
    out = search(lambda aim: aim + r + k * (aim - target), target)
    frames = fake_gripper
    assert len(frames) == len(out.steps) >= 3
    assert frames[0] is None
    first = frames[1]
    assert first[0] == "chosen from" and all(f is first for f in frames[1:])


def test_a_linear_miss_converges_as_the_fixed_point_iteration(fake_gripper):
    """miss = r + K aim with |K| < 1: the fixed-point iteration's error shrinks by K each throw
    (and never gets worse, so the step is never halved)."""
    r, k = np.array([0.02, 0.01]), 0.3
    target = np.array([2.0, 0.0])
    out = search(lambda aim: aim + r + k * (aim - target), target)
    misses = np.array([s.miss for s in out.steps])
    assert np.all(np.diff(misses) < 0)
    # the residual e_{i+1} = -k e_i: the miss falls by |k| per throw
    assert np.allclose(misses[1:] / misses[:-1], k, rtol=1e-6)
    assert misses[-1] <= gr.COMPENSATION_STOP < misses[-2]


def test_across_a_jump_the_halving_walks_up_to_it(fake_gripper):
    """The miss is rA = (-20, 0) mm left of x = 10 mm and rB = (+2, 0) mm right of it, target 0: A's
    answer (x = 20 mm) is in B and B's (x = -2 mm) in A, so no throw lands on the target. The least
    miss any aim point reaches is 10 mm (just left of the jump, landing at 10 - 20 = -10 mm). The
    plain fixed-point iteration would swing between 20 and 22 mm; the search gets within 0.2 mm of
    10 mm and never below it."""
    xb = 0.010
    ra, rb = np.array([-0.020, 0.0]), np.array([0.002, 0.0])
    out = search(lambda aim: aim + (ra if aim[0] < xb else rb), np.zeros(2))
    misses = [s.miss for s in out.steps]
    assert len(out.steps) == gr.COMPENSATION_ITERATIONS and "throws, the least miss" in out.stopped
    best = min(misses)
    assert 0.010 - 1e-12 <= best <= 0.0102
    assert out.compensation_dict()["miss"] == best
    # every aim point is the best one so far minus a halving fraction of its miss
    best_i, scale = 0, 1.0
    for i in range(1, len(out.steps)):
        b = out.steps[best_i]
        assert np.allclose(out.steps[i].aim_point, b.aim_point - scale * (b.landing - 0.0), atol=1e-15)
        if misses[i] < misses[best_i]:
            best_i = i
        else:
            scale *= 0.5


def test_the_search_stops_where_the_aim_leaves_the_reach(fake_gripper):
    out = search(lambda aim: aim + np.array([-0.5, 0.0]), np.array([2.9, 0.0]), reach=3.0)
    assert len(out.steps) == 1 and "out of the arm's reach" in out.stopped
    assert out.steps[0].miss == pytest.approx(0.5)
