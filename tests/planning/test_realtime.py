"""The real-time planner interface: step(x, v_ref, *, t, contacts, footholds), planning/realtime.py.

Checked against references that do not use the planner's constraint code: the ZMP of a plan
against the shapely polygon of the measured stance feet, the ZMP between knots from the plan's
state and jerk (cart-table Taylor expansion), the footspan bounds (26) with numpy on the plan's
footholds, the phase against phase_from_slots, and the plans of a "perfect measurement" loop
(the planner fed its own predictions) against the plain open loop.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Point, Polygon
from shared_walks import assert_counts_match, counts

from centauro_gait.exceptions import ParameterError
from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.planning.baselines.fixed_footsteps import FixedFootstepMPC
from centauro_gait.planning.baselines.nlp import NLPPlanner
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.params import Params
from centauro_gait.planning.phase import phase_from_slots
from centauro_gait.scenario import load_scenario

P = Params()
A, B = discretize(P.dt)
V = np.array([0.1, 0.0])
TOL = 1e-6  # m, geometric tolerance of the support checks (the QP's own is ~1e-9)

PLANNERS = {
    "joint": lambda: WalkingMPC(P),
    "fixed": lambda: FixedFootstepMPC(P),
    "nlp": lambda: NLPPlanner(P),
}


def predicted(plan) -> dict:
    """What a perfect measurement at the plan's next knot says: time, stance, footholds."""
    return {
        "t": float(plan.t[1]),
        "contacts": plan.phase.stance[1].copy(),
        "footholds": plan.feet_at(1).copy(),
    }


class Walk:
    """A planner walking V on the cart-table model, each call at the measured knot time."""

    def __init__(self, make):
        self.mpc = make()
        self.x = np.zeros(6)
        self.n = 0
        self.plan = self.mpc.step(self.x, V, t=0.0)

    def advance(self, knots: int = 1, **measured):
        """Execute the plan's first interval ``knots`` times (the same jerk while no plan comes:
        a late call), then plan at the measured time with ``measured`` (default: predictions)."""
        for i in range(knots):
            self.x = A @ self.x + B @ self.plan.jerk[min(i, len(self.plan.jerk) - 1)]
        self.n += knots
        meas = predicted(self.plan)
        meas.update(measured)
        meas["t"] = self.n * P.dt
        self.plan = self.mpc.step(self.x, V, **meas)
        return self.plan

    def until(self, cond, t_min: float = 4.0):
        while not (self.n * P.dt >= t_min and cond(self.plan)):
            self.advance()
            assert self.n * P.dt < 30.0, "condition never met"
        return self.plan


def swing_landing_next(plan):
    """The swing of ``plan`` that touches down at knot 1, or None."""
    return next((s for s in plan.phase.swings if abs(s.touchdown - plan.t[1]) < 1e-9), None)


def swing_at_fraction(plan, lo: float, hi: float):
    """The swing in the air at knot 0 of ``plan`` with lo ≤ progress < hi, or None."""
    t = plan.t[0]
    for s in plan.phase.swings:
        if s.lift_off <= t < s.touchdown:
            r = (t - s.lift_off) / (s.touchdown - s.lift_off)
            if lo <= r < hi:
                return s
    return None


def zmp_between(plan, k: int, n: int = 20) -> np.ndarray:
    """(n, 2) ZMP on [t_k, t_k+1] from the plan's state at knot k and jerk u_k (cart-table)."""
    c, dc, ddc = plan.com[k], plan.com_vel[k], plan.com_acc[k]
    u = plan.jerk[k]
    tau = np.linspace(0.0, P.dt, n)[:, None]
    pos = c + dc * tau + ddc * tau**2 / 2 + u * tau**3 / 6
    acc = ddc + u * tau
    return pos - acc / P.omega**2


def outside(poly: Polygon, z) -> float:
    """Distance (m) of z outside ``poly`` (0 inside)."""
    pt = Point(z)
    return 0.0 if poly.contains(pt) else poly.exterior.distance(pt)


# ------------------------------------------------------------------------------- regression
@pytest.mark.scenario
def test_perfect_measurement_loop_gives_the_plain_plans():
    """Feeding the planner its own predicted times, contacts and footholds at every step of
    ``report`` gives the plans of the plain open loop (1e-9 m), pushes included."""
    sc = load_scenario("report")
    p = sc.make_params()

    def run(perfect: bool) -> list:
        mpc, x, plans, meas = WalkingMPC(p), np.zeros(6), [], {}
        for k in range(int(round(sc.duration / p.dt))):
            t = k * p.dt
            plan = mpc.step(x, sc.v_ref(t), **(meas if perfect else {}))
            plans.append(plan)
            meas = predicted(plan)
            acc = sc.push_force(t, t + p.dt) / p.mass
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
        assert mpc.events == [] and mpc.clock_offset == 0.0
        return plans

    plain, perfect = run(False), run(True)
    assert len(plain) == len(perfect) == 1200
    for a, b in zip(plain, perfect, strict=True):
        for key in ("t", "com", "com_vel", "zmp", "footholds"):
            np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(b.phase.stance, a.phase.stance)


# --------------------------------------------------------------------------- late touchdown
@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_late_touchdown_holds_the_gait_and_keeps_the_zmp_on_the_measured_stance(name):
    walk = Walk(PLANNERS[name])
    s = swing_landing_next(walk.until(swing_landing_next))
    plain = Walk(PLANNERS[name])  # the same walk without the late touchdown
    plain_plans = [plain.plan]
    while plain.n < walk.n + 3:
        plain_plans.append(plain.advance())
    leg = s.leg
    for late in (1, 2):  # the contacts say the leg still swings for 2 Δt
        contacts = np.ones(4, dtype=bool)
        contacts[leg] = False
        plan = walk.advance(contacts=contacts)
        assert plan.t[0] == pytest.approx(walk.n * P.dt)
        assert walk.mpc.clock_offset == pytest.approx(late * P.dt)
        assert walk.mpc.events[-1].kind == "late" and walk.mpc.events[-1].leg == leg
        assert not plan.phase.stance[0, leg] and not plan.phase.interval_stance[0, leg]
        assert plan.phase.stance[0, contacts].all()
        assert not plan.recovered
        # the ZMP at every knot until the planned landing (knot 1) and between them
        poly = Polygon(plan.footholds[contacts, 0])
        assert poly.is_valid and poly.area > 0.1
        land = int(np.argmax(plan.phase.stance[:, leg]))
        assert land == 1
        for k in range(land + 1):
            assert outside(poly, plan.zmp[k]) <= TOL, (late, k)
        for z in zmp_between(plan, 0):
            assert outside(poly, z) <= TOL, late
    # the leg lands at the third call: the gait goes on 2 Δt later than the plain walk
    plan = walk.advance(contacts=np.ones(4, dtype=bool))
    assert plan.phase.stance[0].all() and walk.mpc.clock_offset == pytest.approx(2 * P.dt)
    ref = plain_plans[walk.n - 2]  # the plain plan of the same gait time
    np.testing.assert_array_equal(plan.phase.stance, ref.phase.stance)
    np.testing.assert_array_equal(plan.phase.foothold, ref.phase.foothold)
    lifts = [x.lift_off for x in plan.phase.swings]
    lifts_plain = [x.lift_off for x in ref.phase.swings]
    # every later slot starts 2 Δt later: the slot of the late leg is 2 Δt longer
    np.testing.assert_allclose(lifts, np.array(lifts_plain) + 2 * P.dt, atol=1e-9)
    # the re-stamped phase is the phase of its slots at the measured time
    ph = plan.phase
    want = phase_from_slots(walk.mpc.gait, ph.t0, ph.slot0, ph.slot_values, ph.partition)
    for key in ("stance", "foothold", "weight", "touchdown", "mid_stance", "interval_stance"):
        np.testing.assert_allclose(getattr(ph, key), getattr(want, key), atol=1e-9)
    assert ph.footspan_combos == want.footspan_combos
    got = [(x.leg, x.slot, x.lift_off, x.touchdown) for x in ph.swings]
    np.testing.assert_allclose(got, [(x.leg, x.slot, x.lift_off, x.touchdown) for x in want.swings])


# -------------------------------------------------------------------------- early touchdown
@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_early_touchdown_stands_from_now_at_the_measured_foothold(name):
    walk = Walk(PLANNERS[name])
    walk.until(lambda pl: swing_at_fraction(pl, 0.5, 0.6) is not None)
    s = swing_at_fraction(walk.plan, 0.5, 0.6)
    # the next call measures the leg in contact, 2 cm short of the planned landing point
    feet = walk.plan.feet_at(1).copy()
    landing = walk.plan.footholds[s.leg, 1]
    feet[s.leg] = landing - np.array([0.02, 0.0])
    contacts = np.ones(4, dtype=bool)
    plan = walk.advance(contacts=contacts, footholds=feet)
    assert walk.mpc.events[-1].kind == "early" and walk.mpc.events[-1].leg == s.leg
    assert plan.phase.stance[0].all() and plan.phase.interval_stance[0].all()
    np.testing.assert_allclose(plan.footholds[s.leg, 0], feet[s.leg], atol=1e-12)
    skipped = round((s.touchdown - walk.n * P.dt) / P.dt)
    assert skipped >= 1 and walk.mpc.clock_offset == pytest.approx(-skipped * P.dt)
    assert plan.t[0] == pytest.approx(walk.n * P.dt)
    for _ in range(3):  # it keeps standing there, the walk goes on
        plan = walk.advance()
        np.testing.assert_allclose(plan.footholds[s.leg, 0], feet[s.leg], atol=1e-12)
    assert not plan.recovered


def test_early_touchdown_without_footholds_stands_where_the_swing_reference_was():
    walk = Walk(PLANNERS["joint"])
    walk.until(lambda pl: swing_at_fraction(pl, 0.6, 0.7) is not None)
    s = swing_at_fraction(walk.plan, 0.6, 0.7)
    ref, _ = walk.mpc.foot_positions(walk.plan, walk.plan.t[1] - 1e-12)
    r = np.clip((walk.plan.t[1] - s.lift_off) / (s.touchdown - s.lift_off), 0, 1)
    r = r * r * (3 - 2 * r)  # smoothstep of foot_positions, evaluated here independently
    want = (1 - r) * walk.plan.footholds[s.leg, 0] + r * walk.plan.footholds[s.leg, 1]
    np.testing.assert_allclose(ref[s.leg], want, atol=1e-9)
    plan = walk.advance(contacts=np.ones(4, dtype=bool), footholds=None)
    np.testing.assert_allclose(plan.footholds[s.leg, 0], want, atol=1e-9)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_lift_off_that_did_not_happen_waits_at_the_lift_off(name):
    walk = Walk(PLANNERS[name])
    walk.until(lambda pl: swing_at_fraction(pl, 0.0, 1e-9) is not None)
    s = swing_at_fraction(walk.plan, 0.0, 1e-9)  # lifts at knot 0 of this plan
    for wait in (1, 2):
        plan = walk.advance(contacts=np.ones(4, dtype=bool))  # still on the ground
        assert walk.mpc.events[-1].kind == "no_lift_off"
        assert walk.mpc.clock_offset == pytest.approx(wait * P.dt)
        # the plan lifts it now: it carries no ZMP from knot 0 on
        assert not plan.phase.interval_stance[0, s.leg]
        np.testing.assert_allclose(plan.footholds[s.leg, 0], walk.mpc.feet[s.leg])
    contacts = np.ones(4, dtype=bool)
    contacts[s.leg] = False
    plan = walk.advance(contacts=contacts)  # lifted: the swing goes on
    assert walk.mpc.clock_offset == pytest.approx(2 * P.dt)
    assert swing_at_fraction(plan, 1e-9, 0.2).leg == s.leg


# ------------------------------------------------------------------------ measured foothold
def footspan_excess(plan) -> float:
    """Largest violation (m) of (26) over the pairs standing together at the plan's knots,
    on the plan's footholds (heading 0: body frame = world frame), (0, 0) left out."""
    worst = 0.0
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = P.footspan_bounds(pidx)
        for k in range(P.M + 1):
            st, fh = plan.phase.stance[k], plan.phase.foothold[k]
            if not (st[i] and st[j]) or (fh[i] == 0 and fh[j] == 0):
                continue
            d = plan.footholds[i, fh[i]] - plan.footholds[j, fh[j]]
            worst = max(worst, float(np.max(lo - d)), float(np.max(d - hi)))
    return worst


@pytest.mark.parametrize("name", sorted(PLANNERS))
@pytest.mark.parametrize("off", [0.03, 0.25], ids=["3cm", "25cm-binding"])
def test_measured_foothold_off_the_plan_is_frozen_and_the_footspan_holds(name, off):
    """The landing leg measured ``off`` along x away from the stance centre (3 cm; 25 cm,
    where the previous plan's predicted footholds would break (26) with it, so that the next
    plans must move theirs): frozen there until it lifts again, and (26) holds on every plan."""
    walk = Walk(PLANNERS[name])
    s = swing_landing_next(walk.until(swing_landing_next))
    feet = walk.plan.feet_at(1).copy()
    outward = np.sign(P.nominal_offsets[s.leg, 0])
    feet[s.leg] = walk.plan.footholds[s.leg, 1] + np.array([outward * off, 0.0])
    old = walk.plan
    plan = walk.advance(footholds=feet)
    np.testing.assert_allclose(plan.footholds[s.leg, 0], feet[s.leg], atol=1e-12)
    if off > 0.1:  # the old predictions with the measured foothold: (26) broken by > 1 cm
        moved = replace(old, footholds=old.footholds.copy())
        moved.footholds[s.leg, 1] = feet[s.leg]
        assert footspan_excess(moved) > 0.01
    checked = 0
    while plan.phase.stance[:2, s.leg].all() and checked < 40:  # until it lifts again
        np.testing.assert_allclose(plan.footholds[s.leg, 0], feet[s.leg], atol=1e-12)
        if name != "fixed":  # the fixed-footstep baseline has no (26): footholds are data
            assert footspan_excess(plan) <= 1e-6
        plan = walk.advance()
        checked += 1
    assert checked > 10


# ------------------------------------------------------------------------------ late calls
@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_call_late_by_three_knots_catches_up(name):
    walk = Walk(PLANNERS[name])
    walk.until(lambda pl: any(pl.t[1] <= s.touchdown <= pl.t[2] for s in pl.phase.swings))
    s = next(s for s in walk.plan.phase.swings if walk.plan.t[1] <= s.touchdown <= walk.plan.t[2])
    landing = walk.plan.footholds[s.leg, 1].copy()
    plain = Walk(PLANNERS[name])
    while plain.n < walk.n + 3:
        plain.advance()
    x0 = walk.x.copy()
    plan = walk.advance(knots=3, contacts=None, footholds=None)
    assert plan.t[0] == pytest.approx(walk.n * P.dt) and walk.mpc.clock_offset == 0.0
    np.testing.assert_array_equal(plan.phase.stance, plain.plan.phase.stance)
    np.testing.assert_array_equal(plan.phase.foothold, plain.plan.phase.foothold)
    np.testing.assert_allclose(plan.footholds[s.leg, 0], landing, atol=1e-12)
    assert not np.allclose(walk.x, x0)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_time_going_backwards_is_refused(name):
    walk = Walk(PLANNERS[name])
    walk.advance()
    with pytest.raises(ParameterError, match=r"^t must not go backwards"):
        walk.mpc.step(walk.x, V, t=0.0)
    plan = walk.mpc.step(walk.x, V, t=walk.n * P.dt)  # the same knot again: re-planned
    assert plan.t[0] == pytest.approx(walk.n * P.dt)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"t": float("nan")}, "t"),
        ({"t": "0.1"}, "t"),
        ({"t": True}, "t"),
        ({"contacts": np.ones(3, dtype=bool)}, "contacts"),
        ({"contacts": np.array([1.0, 1.0, 0.5, 1.0])}, "contacts"),
        ({"contacts": np.array([1, 1, 2, 1])}, "contacts"),
        ({"footholds": np.zeros((4, 3))}, "footholds"),
        ({"footholds": np.full((4, 2), np.inf)}, "footholds"),
        ({"footholds": [["a", "b"]] * 4}, "footholds"),
    ],
)
def test_bad_measurements_name_the_argument(kw, field):
    mpc = WalkingMPC(P)
    with pytest.raises(ParameterError, match=rf"^{field} must"):
        mpc.step(np.zeros(6), V, **kw)


def test_integer_contacts_and_off_grid_time():
    mpc = WalkingMPC(P)
    plan = mpc.step(np.zeros(6), V, t=0.0, contacts=np.ones(4, dtype=int))
    plan = mpc.step(np.zeros(6), V, t=0.5 * P.dt + 1e-3)  # planned from the knot after it
    assert plan.t[0] == pytest.approx(P.dt)
    plan = mpc.step(np.zeros(6), V, t=2 * P.dt + 1e-12)  # on the grid within rounding
    assert plan.t[0] == pytest.approx(2 * P.dt)


def test_cached_and_reference_strategies_agree_on_measured_steps():
    """The same measured sequence (a touchdown 2 Δt late, an early one 2 cm short, a call
    3 Δt late) on the cached strategy (DAQP, phase cache) and the reference one (every matrix
    rebuilt, solved cold): the same plans."""

    def run(fast: bool) -> list:
        walk = Walk(lambda: WalkingMPC(P, fast=fast))
        s = swing_landing_next(walk.until(swing_landing_next))
        plans = []
        for late in (True, True, False):
            contacts = np.ones(4, dtype=bool)
            contacts[s.leg] = not late
            plans.append(walk.advance(contacts=contacts))
        walk.until(lambda pl: swing_at_fraction(pl, 0.5, 0.6) is not None, t_min=0.0)
        e = swing_at_fraction(walk.plan, 0.5, 0.6)
        feet = walk.plan.feet_at(1).copy()
        feet[e.leg] = walk.plan.footholds[e.leg, 1] - np.array([0.02, 0.0])
        plans.append(walk.advance(contacts=np.ones(4, dtype=bool), footholds=feet))
        plans.append(walk.advance(knots=3))
        plans += [walk.advance() for _ in range(5)]
        assert [ev.kind for ev in walk.mpc.events] == ["late", "late", "early"]
        return plans

    for a, b in zip(run(True), run(False), strict=True):
        np.testing.assert_allclose(a.t, b.t, atol=1e-12)
        np.testing.assert_array_equal(a.phase.stance, b.phase.stance)
        for key in ("com", "zmp", "footholds"):
            np.testing.assert_allclose(getattr(a, key), getattr(b, key), atol=1e-6)


class Robot:
    """A cart-table robot whose touchdowns are late by 0-3 calls, or early at 60-90 % of the
    swing and up to 2 cm off the swing reference (seeded): its contacts and footholds."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.fate: dict = {}
        self.waited: dict = {}
        self.down: dict = {}

    def measure(self, mpc, plan) -> tuple[np.ndarray, np.ndarray]:
        t1 = plan.t[1]
        contacts, feet = plan.phase.stance[1].copy(), plan.feet_at(1).copy()
        for s in plan.phase.swings:
            key = (s.leg, s.slot)
            if s.touchdown < t1 - 10 * P.dt or s.lift_off > t1:
                continue
            if key not in self.fate:
                if self.rng.random() < 0.3:
                    off = self.rng.uniform(-0.02, 0.02, 2)
                    self.fate[key] = ("early", self.rng.uniform(0.6, 0.9), off)
                else:
                    self.fate[key] = ("late", int(self.rng.integers(0, 4)), None)
            kind, a, off = self.fate[key]
            if key in self.down:
                contacts[s.leg], feet[s.leg] = True, self.down[key]
            elif kind == "late" and t1 >= s.touchdown - 1e-9:
                if self.waited.get(key, 0) < a:
                    contacts[s.leg] = False
                    self.waited[key] = self.waited.get(key, 0) + 1
                else:
                    self.down[key] = feet[s.leg].copy()
            elif kind == "early" and s.lift_off <= t1 < s.touchdown:
                if (t1 - s.lift_off) / (s.touchdown - s.lift_off) >= a:
                    pos = mpc.foot_positions(plan, t1 - 1e-12)[0][s.leg] + off
                    contacts[s.leg], feet[s.leg] = True, pos
                    self.down[key] = pos
        return contacts, feet


@pytest.mark.parametrize("name, seed", [("joint", 0), ("joint", 1), ("fixed", 2)])
def test_random_late_and_early_touchdowns_keep_the_executed_zmp_in_the_support(name, seed):
    """20 s forward with every touchdown late by 0-3 Δt or early and off the plan: the ZMP
    executed between every two calls (cart-table, from the plan's state and first jerk) stays
    in the shapely polygon of the legs standing over that interval, no soft recovery, and the
    robot walks on."""
    mpc, robot = PLANNERS[name](), Robot(seed)
    x = np.zeros(6)
    plan = mpc.step(x, V, t=0.0)
    for n in range(1, int(20.0 / P.dt)):
        st = plan.phase.interval_stance[0]
        poly = Polygon(plan.footholds[st, 0])
        for z in zmp_between(plan, 0, 11):
            assert outside(poly, z) <= TOL, n
        contacts, feet = robot.measure(mpc, plan)
        x = A @ x + B @ plan.jerk[0]
        plan = mpc.step(x, V, t=n * P.dt, contacts=contacts, footholds=feet)
        assert not plan.recovered
        assert plan.t[0] == pytest.approx(n * P.dt)
        standing = plan.phase.interval_stance[0]
        assert not (standing & ~contacts).any(), n  # the support only has measured stance legs
    kinds = [e.kind for e in mpc.events]
    assert kinds.count("late") > 10 and kinds.count("early") >= 3 and "lost" not in kinds
    assert x[0] > 1.2  # 0.1 m/s less the waits


def test_a_late_call_while_turning_takes_the_heading_of_now():
    mpc = WalkingMPC(P)
    x, v = np.zeros(6), np.array([0.05, 0.0, 0.1])
    plan = mpc.step(x, v, t=0.0)
    for n in range(1, 61):
        x = A @ x + B @ plan.jerk[0]
        plan = mpc.step(x, v, t=n * P.dt)
    for i in range(3):
        x = A @ x + B @ plan.jerk[i]
    late = mpc.step(x, v, t=63 * P.dt)
    assert plan.yaw[3] != plan.yaw[1]
    assert late.yaw[0] == pytest.approx(plan.yaw[3], abs=1e-12)


def test_prefetch_follows_the_gait_clock_after_a_late_touchdown():
    """After a late touchdown (clock offset 2 Δt), ``prefetch`` prepares the next step on the
    gait clock: the plans equal a twin without prefetch (1e-12 m), and the steps whose
    command and measurement go as predicted use what prefetch prepared (with the measured-time
    plan instead, every touchdown after the offset would miss its prefetched feet data)."""
    walk, twin = Walk(lambda: WalkingMPC(P, fast=True)), Walk(lambda: WalkingMPC(P, fast=True))
    s = swing_landing_next(walk.until(swing_landing_next))
    twin.until(lambda p: twin.n >= walk.n)
    for _ in range(2):  # the contacts say the leg still swings for 2 Δt
        contacts = np.ones(4, dtype=bool)
        contacts[s.leg] = False
        walk.advance(contacts=contacts)
        twin.advance(contacts=contacts)
    assert walk.mpc.clock_offset == pytest.approx(2 * P.dt)
    used = unused = 0
    for _ in range(200):  # 10 s: four touchdowns at least
        before = counts(walk.mpc.strategy)["prepared"]
        walk.mpc.prefetch()
        a, b = walk.advance(), twin.advance()
        for f in ("com", "zmp", "footholds"):
            assert np.abs(getattr(a, f) - getattr(b, f)).max() <= 1e-12, f
        if counts(walk.mpc.strategy)["prepared"] > before:
            used += 1
        else:
            unused += 1
    assert_counts_match(walk.mpc.strategy)
    assert used >= 0.95 * (used + unused), (used, unused)
