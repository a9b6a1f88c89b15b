"""Throw trajectories (spec sections 4 and 5): Ruckig segments, sampling, limit checks, and the check
of the least-displacement formula against the study's printed Eq. 15."""

import math

import numpy as np
import pytest
import ruckig

from simthrow.errors import LimitError
from simthrow.experiments.displacement import displacement_comparison, displacement_table
from simthrow.model.limits import Limits, displacement, max_speed_for_displacement, study_eq15_displacement
from simthrow.trajectory.throw import LimitMargins, ThrowTrajectory, plan_throw

PI = math.pi
Q_RANGE = math.radians(150.0)


def arm_limits(n, accel, jerk):
    return Limits(q_min=np.full(n, -Q_RANGE), q_max=np.full(n, Q_RANGE), velocity=np.full(n, PI),
                  accel=accel, jerk=jerk)


def ruckig_from_rest(v, a, j):
    """Ruckig's time-optimal trajectory from rest to velocity v with zero final acceleration, position
    free (velocity control interface). Returns (displacement, duration)."""
    inp = ruckig.InputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_velocity, inp.target_acceleration = [v], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [abs(v) * (1 + 1e-9) + 1e-12], [a], [j]
    traj = ruckig.Trajectory(1)
    assert ruckig.Ruckig(1).calculate(inp, traj) == ruckig.Result.Working
    return traj.at_time(traj.duration)[0][0], traj.duration


def ruckig_to_release(start, v, a, j):
    """Position-controlled Ruckig trajectory from rest at -start to (0, v, 0). Returns the trajectory."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [-start], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [0.0], [v], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v * (1 + 1e-9)], [a], [j]
    traj = ruckig.Trajectory(1)
    assert ruckig.Ruckig(1).calculate(inp, traj) == ruckig.Result.Working
    return traj


def closed_form_time(v, a, j=None):
    """Time-optimal duration from rest to speed v (zero final acceleration)."""
    v = abs(v)
    if j is None:
        return v / a
    if v >= a * a / j:  # jerk up for a/j, hold a, jerk down for a/j
        return 2 * a / j + (v - a * a / j) / a
    return 2 * math.sqrt(v / j)  # triangular acceleration peaking at sqrt(v j) < a


def random_ktop_state(rng, lim, on_bound=False):
    """A release state satisfying Eq. 16: |qdot| <= qdot_max, q_R - dq >= q_min, q_R + dq <= q_max.
    Some joints get exactly qdot_max, some zero speed, and with on_bound the start pose on the bound."""
    n = lim.n
    room = (lim.q_max - lim.q_min) / 2.0
    vcap = np.minimum(lim.velocity, max_speed_for_displacement(room, lim.accel, lim.jerk))
    speed = rng.uniform(0.0, 1.0, n) * vcap
    speed[rng.uniform(size=n) < 0.2] = 0.0
    at_cap = rng.uniform(size=n) < 0.2
    speed[at_cap] = vcap[at_cap]
    qdot = speed * rng.choice([-1.0, 1.0], n)
    dq = displacement(speed, lim.accel, lim.jerk)
    lo, hi = lim.q_min + dq, lim.q_max - dq
    hi = np.maximum(hi, lo)
    q = rng.uniform(lo, hi)
    if on_bound:  # the start pose exactly on the bound the motion comes from
        q = np.where(qdot > 0, lim.q_min + dq, np.where(qdot < 0, lim.q_max - dq, q))
    return q, qdot


@pytest.fixture(params=["jerk", "accel_only"])
def throw6(request):
    jerk = np.array([100.0, 100.0, 50.0, 20.0, 20.0, 200.0]) if request.param == "jerk" else None
    lim = arm_limits(6, np.array([10.0, 10.0, 5.0, 2.0, 1.0, 10.0]), jerk)
    q = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -1.0])
    qd = np.array([PI, -1.0, 0.3, 0.0, 0.8, -PI])
    return lim, plan_throw(q, qd, lim)


# --- sampling ------------------------------------------------------------------------------------

def test_numpy_sampling_matches_ruckig_at_time(throw6):
    lim, tr = throw6
    rng = np.random.default_rng(1)
    ts = rng.uniform(-0.05, tr.duration + 0.05, 400)
    mine = tr.sample(ts)
    ref = tr.sample_ruckig(ts)
    for name, a, b in zip(("q", "qd", "qdd"), mine, ref):
        assert a.shape == (400, 6)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, err_msg=name)
    # scalar time gives (n,) arrays and the same numbers
    q, qd, qdd = tr.sample(float(ts[7]))
    assert q.shape == (6,)
    np.testing.assert_allclose(q, mine[0][7], atol=0)
    assert tr.jerk_at(ts).shape == (400, 6)


def test_release_and_rest_states(throw6):
    lim, tr = throw6
    q, qd, qdd = tr.sample(tr.release_time)
    np.testing.assert_allclose(q, tr.q_release, atol=1e-9)
    np.testing.assert_allclose(qd, tr.qdot_release, atol=1e-9)
    if lim.jerk is not None:
        # jerk-limited: acceleration is continuous and zero at the release
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    for t in (0.0, tr.duration):
        q, qd, qdd = tr.sample(t)
        np.testing.assert_allclose(qd, 0.0, atol=1e-9)
        if lim.jerk is not None:
            np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.sample(0.0)[0], tr.q_start, atol=1e-12)
    np.testing.assert_allclose(tr.sample(tr.duration)[0], tr.q_end, atol=1e-9)
    # at rest (acceleration zero too) just before the start and after the end
    for t in (-1e-6, tr.duration + 1e-6):
        _, qd, qdd = tr.sample(t)
        np.testing.assert_allclose(qd, 0.0, atol=1e-9)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    # the joint with zero release speed never moves
    q_all = tr.sample(np.linspace(0, tr.duration, 500))[0]
    np.testing.assert_allclose(q_all[:, 3], 0.0, atol=0)


def test_acceleration_only_release_has_bang_bang_step():
    """Without a jerk limit the time-optimal profile is bang-bang: full acceleration right up to the
    release, then full braking; sample() is right-continuous, so at t_R it shows the braking value."""
    lim = arm_limits(6, np.array([10.0, 10.0, 5.0, 2.0, 1.0, 10.0]), None)
    tr = plan_throw([0.1, -0.2, 0.3, 0.0, 0.5, -1.0], [PI, -1.0, 0.3, 0.0, 0.8, -PI], lim)
    moving = tr.qdot_release != 0
    before = tr.sample(tr.release_time - 1e-6)[2]
    at = tr.sample(tr.release_time)[2]
    np.testing.assert_allclose(before[moving], np.sign(tr.qdot_release[moving]) * lim.accel[moving], atol=1e-9)
    np.testing.assert_allclose(at[moving], -np.sign(tr.qdot_release[moving]) * lim.accel[moving], atol=1e-9)


def test_all_joints_arrive_together_time_optimally(throw6):
    """t_R is the slowest joint's own minimum time; each faster joint waits at rest and then moves
    time-optimally, so it leaves its start pose exactly T_i before t_R."""
    lim, tr = throw6
    T = np.array([closed_form_time(v, a, None if lim.jerk is None else j)
                  for v, a, j in zip(tr.qdot_release, lim.accel, lim.jerk if lim.jerk is not None else lim.accel)])
    assert tr.release_time == pytest.approx(T.max(), abs=1e-12)
    assert tr.duration == pytest.approx(2 * T.max(), abs=1e-12)  # stopping is the time reverse of starting
    for i in np.nonzero(tr.qdot_release)[0]:
        t_go = tr.release_time - T[i]
        q_before = tr.sample(t_go - 1e-4)[0][i] if t_go > 1e-4 else tr.q_start[i]
        assert q_before == pytest.approx(tr.q_start[i], abs=1e-15)
        assert abs(tr.sample(t_go + 1e-3)[1][i]) > 0
        # and stops T[i] after the release
        assert tr.sample(tr.release_time + T[i] + 1e-9)[1][i] == pytest.approx(0.0, abs=1e-12)
        assert abs(tr.sample(tr.release_time + T[i] - 1e-3)[1][i]) > 0


# --- start pose, durations -----------------------------------------------------------------------

@pytest.mark.parametrize("jerk", [None, 100.0, 20.0, 5.0])
@pytest.mark.parametrize("v", [PI, -PI, 0.5, -0.02, 1.0, 1e-6])
@pytest.mark.parametrize("a", [10.0, 1.0, 0.5])
def test_start_pose_and_duration_closed_form(v, a, jerk):
    lim = Limits(q_min=[-50.0], q_max=[50.0], velocity=[PI], accel=[a], jerk=None if jerk is None else [jerk])
    tr = plan_throw([0.3], [v], lim)
    dq = displacement(abs(v), a, jerk)
    assert tr.q_release[0] - tr.q_start[0] == pytest.approx(math.copysign(dq, v), abs=1e-12)
    assert tr.q_end[0] - tr.q_release[0] == pytest.approx(math.copysign(dq, v), abs=1e-12)
    assert tr.release_time == pytest.approx(closed_form_time(v, a, jerk), rel=1e-12, abs=1e-15)
    assert tr.duration == pytest.approx(2 * closed_form_time(v, a, jerk), rel=1e-12, abs=1e-15)
    m = tr.check(lim)
    assert m.acceleration >= -1e-9 and m.velocity >= -1e-9
    # a limit is active: the profile is time-optimal (bang-bang in the highest derivative)
    if jerk is not None:
        assert m.jerk == pytest.approx(0.0, abs=1e-9)
    else:
        assert m.acceleration == pytest.approx(0.0, abs=1e-9)


def test_acceleration_is_required():
    lim = Limits(q_min=[-1.0], q_max=[1.0], velocity=[PI])
    with pytest.raises(LimitError, match="acceleration"):
        plan_throw([0.0], [1.0], lim)


def test_no_motion():
    lim = arm_limits(3, 10.0, 100.0)
    tr = plan_throw([0.1, 0.2, 0.3], [0.0, 0.0, 0.0], lim)
    assert tr.release_time == 0.0 and tr.duration == 0.0
    np.testing.assert_array_equal(tr.q_start, [0.1, 0.2, 0.3])
    assert tr.check(lim).ok()


def test_to_dict():
    lim = arm_limits(2, 10.0, None)
    tr = plan_throw([0.0, 0.1], [1.0, -2.0], lim)
    d = tr.to_dict()
    assert set(d) >= {"duration", "release_time", "q_start", "q_end"}
    assert d["q_start"] == pytest.approx([-0.05, 0.3])
    m = tr.check(lim)
    assert isinstance(m, LimitMargins) and m.jerk is None
    assert m.to_dict() == {"position": m.position, "velocity": m.velocity,
                           "acceleration": m.acceleration, "jerk": None}
    assert isinstance(tr, ThrowTrajectory)


# --- limit checks --------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [3, 6])
def test_random_ktop_states_respect_every_limit(n):
    """Any release state that satisfies the KTOP constraints (Eq. 16) has a trajectory within all
    limits; with the start or end pose on the bound the position margin is zero, not negative."""
    rng = np.random.default_rng(100 + n)
    worst = {"position": math.inf, "velocity": math.inf, "acceleration": math.inf, "jerk": math.inf}
    for k in range(100):
        accel = rng.uniform(0.5, 10.0, n)
        jerk = rng.uniform(5.0, 200.0, n) if k % 4 else None
        lim = arm_limits(n, accel, jerk)
        on_bound = k % 3 == 0
        q, qd = random_ktop_state(rng, lim, on_bound=on_bound)
        tr = plan_throw(q, qd, lim)
        m = tr.check(lim, dt=5e-3)
        assert m.ok(1e-9), (k, m, q, qd)
        for key, val in m.to_dict().items():
            if val is not None:
                worst[key] = min(worst[key], val)
        if on_bound and np.any(qd != 0):
            assert m.position == pytest.approx(0.0, abs=1e-9)
    assert min(worst.values()) >= -1e-9
    assert worst["velocity"] == pytest.approx(0.0, abs=1e-12)  # some throws at full speed were tested


def test_check_is_exact_not_grid_dependent():
    """check() also evaluates every switching time and the interior zero crossings of velocity and
    acceleration, so a coarse grid finds the same worst margins as a very fine one."""
    rng = np.random.default_rng(5)
    lim = arm_limits(6, rng.uniform(0.5, 10, 6), rng.uniform(5, 200, 6))
    q, qd = random_ktop_state(rng, lim)
    tr = plan_throw(q, qd, lim)
    tight = lim.with_(velocity=np.abs(qd) * 0.9 + 0.01, accel=lim.accel * 0.7, jerk=lim.jerk * 0.8)
    coarse = tr.check(tight, dt=10.0)
    fine = tr.check(tight, dt=1e-5)
    for key in ("position", "velocity", "acceleration", "jerk"):
        assert getattr(coarse, key) == pytest.approx(getattr(fine, key), abs=1e-12), key
    assert coarse.acceleration < 0 and coarse.jerk < 0


def test_violating_ktop_constraint_gives_negative_position_margin():
    """A release closer to the bound than the least displacement cannot be reached from rest inside
    the bounds: the start pose falls outside by exactly the missing room."""
    lim = arm_limits(3, 10.0, 100.0)
    v = np.array([PI, -2.0, 0.0])
    dq = displacement(np.abs(v), 10.0, 100.0)
    q = np.array([-Q_RANGE + dq[0] - 0.05, 0.0, 0.0])
    m = plan_throw(q, v, lim).check(lim)
    assert m.position == pytest.approx(-0.05, abs=1e-9)
    assert not m.ok()
    # the mirror case: the stop runs past the upper bound
    q = np.array([Q_RANGE - dq[0] + 0.02, 0.0, 0.0])
    assert plan_throw(q, v, lim).check(lim).position == pytest.approx(-0.02, abs=1e-9)
    # and a release faster than the speed limit shows as a negative velocity margin
    m = plan_throw(np.zeros(3), np.array([PI + 0.1, 0.0, 0.0]), lim).check(lim)
    assert m.velocity == pytest.approx(-0.1, abs=1e-9) and m.position > 0


def test_release_on_bound_clips_rounding():
    """q_R = q_min + dq rounds; the start pose must still not fall below q_min."""
    rng = np.random.default_rng(9)
    for _ in range(300):
        a, j, v = rng.uniform(0.5, 10), rng.uniform(5, 200), rng.uniform(0.01, PI)
        q_min = rng.uniform(-3, -1)
        lim = Limits(q_min=[q_min], q_max=[q_min + 30.0], velocity=[PI], accel=[a], jerk=[j])
        q_r = q_min + float(displacement(v, a, j))
        tr = plan_throw([q_r], [v], lim)
        assert tr.q_start[0] >= q_min
        assert tr.check(lim).position >= 0.0


# --- the displacement formula (spec section 4) ---------------------------------------------------

GRID = [(v, a, j) for v in (0.01, 0.1, 0.5, 1.0, 2.0, PI) for a in (0.5, 1.0, 2.5, 10.0)
        for j in (5.0, 20.0, 100.0, 200.0)]


def test_spec_displacement_is_what_a_time_optimal_profile_from_rest_needs():
    branches = set()
    for v, a, j in GRID:
        dq, T = ruckig_from_rest(v, a, j)
        assert dq == pytest.approx(float(displacement(v, a, j)), abs=1e-9), (v, a, j)
        assert T == pytest.approx(closed_form_time(v, a, j), abs=1e-9), (v, a, j)
        branches.add(v >= a * a / j)
    assert branches == {True, False}  # both branches of the formula covered
    for v, a in [(0.3, 1.0), (PI, 10.0), (PI, 0.5)]:  # acceleration only: Eq. 14
        dq, T = ruckig_from_rest(v, a, math.inf)
        assert dq == pytest.approx(v * v / (2 * a), abs=1e-9)
        assert T == pytest.approx(v / a, abs=1e-9)


def test_study_eq15_underestimates_by_the_jerk_phases():
    """Eq. 15 is the displacement of the constant-acceleration phase alone,
    v^2/(2a) - v a/(2j); it leaves out the two jerk phases, which together cover v a / j."""
    for v, a, j in GRID:
        eq15 = float(study_eq15_displacement(v, a, j))
        spec = float(displacement(v, a, j))
        if v >= a * a / j:
            assert spec - eq15 == pytest.approx(v * a / j, abs=1e-12)
            assert eq15 == pytest.approx(v * v / (2 * a) - v * a / (2 * j), abs=1e-12)
        else:  # below the knee it is negative: no start pose at all
            assert eq15 < 0


def test_eq15_start_needs_a_backward_swing_and_breaks_the_bound():
    """From rest at q_R - eq15, the only way Ruckig finds to arrive at (q_R, v, 0) first moves
    backwards past the start: with the release on the bound (q_min = q_R - eq15), the trajectory
    leaves the position range. From the spec's start it moves monotonically."""
    for v, a, j in GRID:
        if v < a * a / j:
            continue
        eq15 = float(study_eq15_displacement(v, a, j))
        traj = ruckig_to_release(eq15, v, a, j)
        lowest = traj.position_extrema[0].min
        assert lowest < -eq15 - 1e-6, (v, a, j)  # below the start: outside [q_min, q_max]
        assert traj.duration > closed_form_time(v, a, j) + 1e-6
        spec = float(displacement(v, a, j))
        traj = ruckig_to_release(spec, v, a, j)
        assert traj.position_extrema[0].min >= -spec - 1e-9
        assert traj.duration == pytest.approx(closed_form_time(v, a, j), abs=1e-9)


def test_displacement_numbers_for_a10_j100_vpi():
    row = displacement_comparison(PI, 10.0, 100.0)
    print("\nv=pi a=10 j=100:", {k: row[k] for k in ("spec", "ruckig", "eq15", "eq15_room", "eq15_backwards",
                                                    "t_opt", "eq15_duration")})
    assert row["spec"] == pytest.approx(PI ** 2 / 20 + PI / 20, abs=1e-12)  # 0.650560
    assert row["ruckig"] == pytest.approx(row["spec"], abs=1e-9)
    assert row["eq15"] == pytest.approx(PI ** 2 / 20 - PI / 20, abs=1e-12)  # 0.336401
    assert row["spec"] - row["eq15"] == pytest.approx(PI / 10, abs=1e-12)  # v a / j
    # planned from the Eq. 15 start, the motion swings back to q_R - 0.6110, 0.2746 past its start,
    # and takes 0.7825 s instead of the time-optimal 0.4142 s
    assert row["eq15_room"] == pytest.approx(0.6109763, abs=1e-6)
    assert row["eq15_backwards"] == pytest.approx(0.2745757, abs=1e-6)
    assert row["t_opt"] == pytest.approx(0.2 + (PI - 1) / 10, abs=1e-12)
    assert row["eq15_duration"] == pytest.approx(0.7824848, abs=1e-6)
    table = displacement_table([(PI, 10.0, 100.0), (0.5, 10.0, 100.0)])
    assert table.count("\n") == 3 and "0.6506" in table
