"""The fuel-aware mixed-integer allocation: exact against enumeration, hand cases, failures."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import linprog, lsq_linear

from lander_control import ControllerConfig, LanderController
from lander_control.allocation import allocation_matrix, wrench_residual_n
from lander_control.miqp_allocation import (
    ON_CHARGE_RATIO,
    PATTERN_QP_ITERATION_LIMIT,
    MiqpAllocator,
)

pytestmark = pytest.mark.pure

PATTERNS = [np.array(p, dtype=bool) for p in itertools.product([False, True], repeat=8)]


def make(
    profile, incumbent=False, pattern_bounds=True, **params
) -> tuple[MiqpAllocator, np.ndarray]:
    th = profile.thrusters
    a = allocation_matrix(th.positions_body_m, th.directions_body, profile.body.com_estimate_body_m)
    cfg = ControllerConfig.from_mapping({"allocation_method": "miqp", **params})
    alloc = MiqpAllocator(
        a,
        th.clip,
        profile.body.torque_norm_m,
        cfg,
        incumbent=incumbent,
        pattern_bounds=pattern_bounds,
    )
    return alloc, a


def pattern_value(profile, a: np.ndarray, wrench: np.ndarray, on: np.ndarray, c, eps) -> float:
    """V_S: the best cost with exactly ``on`` thrusters on, by BVLS (as enumerate_optimum)."""
    clip = profile.thrusters.clip
    rho, j = clip.max_n, profile.body.torque_norm_m
    m = clip.min_on_n / rho
    scale = np.array([1, 1, 1, 1 / j, 1 / j, 1 / j])
    a_s, b = scale[:, None] * a, scale * wrench / rho
    x = np.zeros(8)
    k = int(on.sum())
    if k:
        mat = np.vstack([a_s[:, on], np.sqrt(eps) * np.eye(k)])
        rhs = np.concatenate([b, np.full(k, np.sqrt(eps) * (m - c / eps))])
        x[on] = lsq_linear(mat, rhs, bounds=(m, 1.0), method="bvls", tol=1e-14).x
    r = a_s @ x - b
    tie = np.sum(((x - m) ** 2 + ON_CHARGE_RATIO * m * m)[on])
    return 0.5 * r @ r + c * x.sum() + 0.5 * eps * tie


def limit_iterations(alloc: MiqpAllocator, pattern_qp: int, daqp: int) -> None:
    """Iteration limits of both solvers: the pattern QPs of the kept bounds, then DAQP's."""
    alloc._qp_iteration_limit = pattern_qp
    alloc._model.settings = {"iter_limit": daqp}


def enumerate_optimum(profile, a: np.ndarray, wrench: np.ndarray, c: float, eps: float):
    """Best cost over all 256 on/off patterns, each a bounded least-squares problem (BVLS).

    For a pattern, J = 1/2 |A_s x - b|^2 + c sum x + eps/2 |x - m|^2 + const on the "on" set
    equals 1/2 |[A_s; sqrt(eps) I] x - [b; sqrt(eps) (m - c / eps)]|^2 + const: the linear fuel
    term is absorbed by completing the square in the tie-break, so scipy's BVLS solves it.
    """
    clip = profile.thrusters.clip
    rho, j = clip.max_n, profile.body.torque_norm_m
    m = clip.min_on_n / rho
    scale = np.array([1, 1, 1, 1 / j, 1 / j, 1 / j])
    a_s = scale[:, None] * a
    b = scale * wrench / rho
    best_cost, best_x = np.inf, None
    for on in PATTERNS:
        x = np.zeros(8)
        k = int(on.sum())
        if k:
            mat = np.vstack([a_s[:, on], np.sqrt(eps) * np.eye(k)])
            rhs = np.concatenate([b, np.full(k, np.sqrt(eps) * (m - c / eps))])
            x[on] = lsq_linear(mat, rhs, bounds=(m, 1.0), method="bvls", tol=1e-14).x
        r = a_s @ x - b
        tie = np.sum(((x - m) ** 2 + ON_CHARGE_RATIO * m * m)[on])
        cost = 0.5 * r @ r + c * x.sum() + 0.5 * eps * tie
        if cost < best_cost:
            best_cost, best_x = cost, x * rho
    return best_cost, best_x


def random_wrenches(profile, a: np.ndarray, seed: int, count: int) -> list[np.ndarray]:
    """Reachable wrenches, then the same pushed out of reach and scaled down (small thrusts)."""
    rng = np.random.default_rng(seed)
    rho = profile.thrusters.clip.max_n
    out = []
    for _ in range(count):
        t = rng.uniform(0.0, 0.6, size=8) * rho * (rng.uniform(size=8) < 0.7)
        w = a @ t
        kind = rng.integers(3)
        if kind == 1:
            w = w + rng.normal(0.0, 0.2 * rho, size=6)  # mostly out of reach
        elif kind == 2:
            w = 0.05 * w  # small demands: thrusters near and below min_on
        out.append(w)
    return out


@pytest.mark.parametrize("profile_name", ["gfold", "paper"])
@pytest.mark.parametrize("fuel_weight", [1e-6, 1e-3])
def test_solution_is_the_enumerated_optimum(request, profile_name, fuel_weight) -> None:
    profile = request.getfixturevalue(profile_name)
    alloc, a = make(profile, miqp_fuel_weight=fuel_weight)
    clip = profile.thrusters.clip
    for w in random_wrenches(profile, a, seed=3, count=12):
        res = alloc.solve(w)
        assert res.success, res.message
        best, _ = enumerate_optimum(profile, a, w, fuel_weight, alloc.regularisation)
        # global optimum: the same cost as the best of all 256 patterns (up to solver tolerance)
        cost = alloc.objective(res.thrust_n, w)
        assert cost == pytest.approx(best, rel=1e-7, abs=1e-12)
        assert cost >= best - 1e-12
        # the on/off rule holds exactly: the plant's clip changes nothing
        assert_allclose(clip.apply(res.thrust_n), res.thrust_n, rtol=0, atol=0)
        assert res.residual_n == pytest.approx(wrench_residual_n(a, res.thrust_n, w, 1.0))


def test_incumbent_bound_gives_the_same_answers(paper) -> None:
    plain, a = make(paper)
    bounded, _ = make(paper, incumbent=True)
    # a slowly varying sequence, as from consecutive ticks
    base = random_wrenches(paper, a, seed=11, count=6)
    seq = [w0 + k * 0.01 * (w1 - w0) for w0, w1 in itertools.pairwise(base) for k in range(5)]
    for w in seq:
        r1, r2 = plain.solve(w), bounded.solve(w)
        assert r1.success and r2.success
        c1, c2 = plain.objective(r1.thrust_n, w), bounded.objective(r2.thrust_n, w)
        assert c2 == pytest.approx(c1, rel=1e-9, abs=1e-13)


def test_hover_on_gfoldlander_uses_the_four_lower_thrusters(gfold) -> None:
    c = 1e-6
    alloc, a = make(gfold, miqp_fuel_weight=c)
    weight = gfold.wet_mass_kg * 9.80665
    res = alloc.solve(np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0]))
    assert res.success and tuple(res.on) == (False,) * 4 + (True,) * 4
    lower = res.thrust_n[4:]
    # even along the fuel-neutral alternation, to a few times DAQP's primal tolerance (0.02 N)
    assert_allclose(lower, lower.mean(), rtol=0, atol=0.05)
    # stationarity along one lower column: -r_z + c + eps (x - m) = 0 in units of rho_2, so the
    # lift falls short of the weight by rho_2 (c + eps (x - m)), shared by four thrusters
    rho, m = gfold.thrusters.clip.max_n, gfold.thrusters.clip.min_on_n / gfold.thrusters.clip.max_n
    eps = alloc.regularisation
    x = lower.mean() / rho
    assert lower.sum() == pytest.approx(weight - rho * (c + eps * (x - m)), abs=0.05)
    assert weight - lower.sum() < 0.1  # newtons


def test_hover_on_paper_is_a_diagonal_pair(paper) -> None:
    # four lower thrusters at rho_1 lift more than the wet vehicle weighs, three cannot balance
    # their torque: the exact answer is one diagonal pair carrying half the weight each
    alloc, _ = make(paper)
    weight = paper.wet_mass_kg * 9.81
    assert weight / 4 < paper.thrusters.clip.min_on_n < weight / 2
    res = alloc.solve(np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0]))
    assert res.success
    assert tuple(res.on)[:4] == (False,) * 4
    assert tuple(res.on)[4:] in ((True, False, True, False), (False, True, False, True))
    on = res.thrust_n[4:][res.on[4:]]
    clip = paper.thrusters.clip
    rho, m, x = clip.max_n, clip.min_on_n / clip.max_n, on.mean() / clip.max_n
    # the fuel weight's shortfall, as for four thrusters on gfoldlander (stationarity in Fz), to
    # a few times DAQP's primal tolerance (1e-6 rho_2 = 0.024 N)
    shortfall = rho * (alloc.fuel_weight + alloc.regularisation * (x - m))
    assert on.sum() == pytest.approx(weight - shortfall, abs=0.05)
    assert_allclose(on, on.mean(), rtol=0, atol=0.05)
    assert res.residual_n < 0.1
    # the paper's SLSQP puts weight / 4 on each, which its clip raises to rho_1: |Q| = 4 rho_1 - W
    slsqp = LanderController(paper, ControllerConfig())
    _, t, _ = slsqp.allocate(np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0]))
    clipped = paper.thrusters.clip.apply(t)
    assert slsqp.allocator.residual_n(clipped, [0, 0, weight, 0, 0, 0]) == pytest.approx(
        4 * paper.thrusters.clip.min_on_n - weight, rel=1e-6
    )


def test_null_space_waste_is_removed(gfold) -> None:
    # a reachable wrench with every thrust well above min_on: the least-fuel thrusts by LP
    alloc, a = make(gfold)
    rho = gfold.thrusters.clip.max_n
    w = np.array([2500.0, -1500.0, 21000.0, -400.0, 700.0, 150.0])
    lp = linprog(np.ones(8), A_eq=a, b_eq=w, bounds=[(0.0, rho)] * 8, method="highs")
    assert lp.status == 0
    res = alloc.solve(w)
    assert res.success
    assert res.residual_n < 1.0  # newtons: the fuel weight trades this much for propellant
    # no other thrusts make the wrench it delivers for less propellant (up to the tie-break)
    delivered = a @ res.thrust_n
    lp_own = linprog(np.ones(8), A_eq=a, b_eq=delivered, bounds=[(0.0, rho)] * 8, method="highs")
    assert res.thrust_n.sum() == pytest.approx(lp_own.fun, abs=0.05)
    assert abs(res.thrust_n.sum() - lp.fun) < 5.0
    assert not all(tuple(res.on)[:4])  # all four upper thrusters on is the wasted null direction


def test_out_of_reach_is_the_closest_wrench_not_a_failure(gfold) -> None:
    alloc, _ = make(gfold)
    w = np.array([0.0, 0.0, -1000.0, 0.0, 0.0, 0.0])  # thrusters only push
    res = alloc.solve(w)
    assert res.success
    assert_allclose(res.thrust_n, 0.0, atol=0)
    assert res.residual_n == pytest.approx(1000.0, rel=1e-12)


def test_small_lateral_demand_on_paper_respects_the_minimum(paper) -> None:
    # 500 N sideways: an upper thruster gives 0 or at least 7.28 kN; the optimum is either
    # nothing or opposed thrusters trimming each other, never a thrust inside (0, rho_1)
    alloc, a = make(paper)
    weight = paper.wet_mass_kg * 9.81
    w = np.array([500.0, 0.0, weight, 0.0, 250.0, 0.0])  # with the torque an upper push makes
    res = alloc.solve(w)
    assert res.success
    t = res.thrust_n
    assert np.all((t == 0.0) | (t >= paper.thrusters.clip.min_on_n))
    best, _ = enumerate_optimum(paper, a, w, alloc.fuel_weight, alloc.regularisation)
    assert alloc.objective(t, w) == pytest.approx(best, rel=1e-7, abs=1e-12)


def test_solver_failure_is_reported(gfold) -> None:
    alloc, a = make(gfold)
    limit_iterations(alloc, 1, 1)
    res = alloc.solve(a @ np.full(8, 3000.0) + np.array([900.0, -400.0, 0.0, 0.0, 0.0, 0.0]))
    assert not res.success
    assert res.message == "iteration limit"
    assert np.isnan(res.residual_n)


def test_controller_counts_a_failure_and_falls_back_to_bounded_lsq(gfold) -> None:
    ctrl = LanderController(gfold, ControllerConfig.from_mapping({"allocation_method": "miqp"}))
    assert isinstance(ctrl.allocator, MiqpAllocator)
    w = ctrl.matrix @ np.full(8, 3000.0) + np.array([900.0, -400.0, 0.0, 0.0, 0.0, 0.0])
    limit_iterations(ctrl.allocator, 1, 1)
    result, thrust, used_fallback = ctrl.allocate(w)
    assert used_fallback and not result.success
    assert ctrl.stats.failed_solves == 1 and ctrl.stats.fallback_lsq == 1
    assert ctrl.stats.failure_messages == {"iteration limit": 1}
    assert_allclose(thrust, ctrl.allocator.solve_bounded_lsq(w).thrust_n)
    # the solver recovers: the next tick solves again (no reach check skips it)
    limit_iterations(ctrl.allocator, PATTERN_QP_ITERATION_LIMIT, 10000)
    result, thrust, used_fallback = ctrl.allocate(w)
    assert result.success and not used_fallback
    assert ctrl.stats.solves == 2 and ctrl.stats.unreachable == 0


def test_no_on_off_rule_is_a_plain_qp(gfold) -> None:
    from dataclasses import replace

    th = gfold.thrusters
    clip = replace(th.clip, min_on_n=0.0, off_below_n=0.0)
    a = allocation_matrix(th.positions_body_m, th.directions_body, gfold.body.com_estimate_body_m)
    cfg = ControllerConfig.from_mapping({"allocation_method": "miqp"})
    alloc = MiqpAllocator(a, clip, 1.0, cfg)
    w = np.array([300.0, 0.0, 20000.0, 0.0, 150.0, 0.0])
    res = alloc.solve(w)
    assert res.success and res.residual_n < 1.0
    assert np.all(res.thrust_n >= 0.0)


def test_a_wrench_of_the_wrong_shape_is_rejected(gfold) -> None:
    alloc, _ = make(gfold)
    with pytest.raises(ValueError, match=r"wrench must have shape \(6,\), got \(5,\)"):
        alloc.solve(np.zeros(5))


def test_bad_clip_is_rejected(gfold) -> None:
    from dataclasses import replace

    th = gfold.thrusters
    clip = replace(th.clip, min_on_n=th.clip.max_n)
    a = allocation_matrix(th.positions_body_m, th.directions_body, gfold.body.com_estimate_body_m)
    with pytest.raises(ValueError, match=r"thrusters\.clip: need 0 <= min_on_n < max_n"):
        MiqpAllocator(a, clip, 1.0, ControllerConfig())


def test_config_selects_miqp_and_names_bad_weights() -> None:
    from lander_control.config import AllocationMethod
    from lander_core.validate import ConfigError

    cfg = ControllerConfig.from_mapping({"allocation_method": "miqp", "miqp_fuel_weight": 1e-3})
    assert cfg.allocation_method is AllocationMethod.MIQP and cfg.miqp_fuel_weight == 1e-3
    assert ControllerConfig().allocation_method is AllocationMethod.SLSQP  # the paper's default
    with pytest.raises(ConfigError, match=r"control\.miqp_fuel_weight: must be >= 0"):
        ControllerConfig.from_mapping({"miqp_fuel_weight": -1.0})
    with pytest.raises(ConfigError, match=r"control\.miqp_regularisation: must be >= 1e-12"):
        ControllerConfig.from_mapping({"miqp_regularisation": 0.0})


@pytest.mark.parametrize("profile_name", ["gfold", "paper"])
def test_closed_loop_tracks_with_less_propellant_and_nothing_left_to_clip(
    request, profile_name
) -> None:
    from control_plant import PlantState, RigidBodyPlant, line_path, run_closed_loop

    from lander_core import rotations

    profile = request.getfixturevalue(profile_name)
    start, target, t_f = np.array([40.0, 80.0, 100.0]), np.array([-40.0, -10.0, -1.18]), 14.0
    path = line_path(profile, start, target, t_f)
    weight = {"gfold": 1e-6, "paper": 0.01}[profile_name]  # the README's choice per profile
    runs = {}
    for method in ("slsqp", "miqp"):
        cfg = {"allocation_method": method, "miqp_fuel_weight": weight}
        ctrl = LanderController(profile, ControllerConfig.from_mapping(cfg), path)
        plant = RigidBodyPlant(
            profile,
            PlantState(
                start.copy(),
                np.zeros(3),
                rotations.IDENTITY.copy(),
                np.zeros(3),
                profile.wet_mass_kg,
            ),
        )
        runs[method] = (ctrl, run_closed_loop(ctrl, plant, t_f + 4.0, 60.0))
    ctrl, log = runs["miqp"]
    clip = profile.thrusters.clip
    assert ctrl.stats.failed_solves == 0 and ctrl.stats.solves == len(log["t"])
    assert_allclose(np.array([clip.apply(t) for t in log["thrust"]]), log["thrust"], atol=0)
    used = {k: v[1]["mass"][0] - v[1]["mass"][-1] for k, v in runs.items()}
    # gfoldlander: the null-space waste is gone (as slsqp_fuel's test, 20 % at least); paper: the
    # minimum thrust dominates, and the claim is only "less than the paper's allocation"
    assert used["miqp"] < {"gfold": 0.8, "paper": 1.0}[profile_name] * used["slsqp"]
    miss = np.linalg.norm(log["pos"][-1] - target)
    assert np.linalg.norm(log["vel"][-1]) < 0.05
    if profile_name == "gfold":
        # it flies the path as the paper's allocation does (bounds of test_controller's tracking)
        assert np.linalg.norm(log["pos"] - log["ref_pos"], axis=1).max() < 0.05
        assert miss < 0.01
    else:
        # a lateral residual below the dead band r* = rho_2 sqrt(8 c m) is cheaper than lighting
        # the upper thrusters at rho_1, so the position settles within r* / (mass K_p)
        clip = profile.thrusters.clip
        dead_band_n = clip.max_n * np.sqrt(8.0 * weight * clip.min_on_n / clip.max_n)
        assert miss < dead_band_n / (log["mass"][-1] * ctrl.config.kp_position)


def kept_bounds(alloc: MiqpAllocator, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pattern's lower and upper bound on V_S at ``wrench`` from the kept arrays, as the
    compiled tick forms them: plane plus the quadratic outside the range, or the halfspace bound
    along the last residual, whichever is higher."""
    from lander_control import miqp_certificate as mc

    b = alloc._b_of_w * wrench
    bounds, a, m = alloc._bounds, alloc._a, alloc._m
    per_on = alloc.fuel_weight * m + 0.5 * alloc.regularisation * ON_CHARGE_RATIO * m * m
    lower = bounds[mc.COL_ALPHA] + b @ bounds[mc.COL_G : mc.COL_G + 6]
    for s in range(mc.N_PATTERNS):
        nb = alloc._perp[s, :, : alloc._n_perp[s]].T @ b
        lower[s] += 0.5 * nb @ nb
        g = bounds[mc.COL_G : mc.COL_G + 6, s]
        if g @ g > 1e-18:
            u = g / np.linalg.norm(g)
            on = alloc._on_table[s]
            d = u @ a[:, on]
            short = u @ b - np.sum(np.maximum(d, m * d))
            if short > 0.0:
                half = 0.5 * nb @ nb + 0.5 * short**2 + on.sum() * per_on
                lower[s] = max(lower[s], half)
    upper = bounds[mc.COL_GAMMA] - b @ bounds[mc.COL_P : mc.COL_P + 6] + 0.5 * b @ b
    return lower, upper


@pytest.mark.parametrize("profile_name", ["gfold", "paper"])
def test_kept_bounds_enclose_every_pattern_value(request, profile_name) -> None:
    # the certificate's premise: after any history, for any wrench, each of the 256 patterns'
    # lower bound is at most its optimal value and its upper bound at least (and is a real cost)
    profile = request.getfixturevalue(profile_name)
    c = {"gfold": 1e-6, "paper": 0.01}[profile_name]
    alloc, a = make(profile, miqp_fuel_weight=c)
    history = random_wrenches(profile, a, seed=5, count=8)
    for w in history:
        assert alloc.solve(w).success
    probes = random_wrenches(profile, a, seed=6, count=3) + [history[-1] * 1.02]
    eps = alloc.regularisation
    for w in probes:
        lower, upper = kept_bounds(alloc, w)
        # pattern s has thruster i on when bit i of s is set
        values = np.array(
            [pattern_value(profile, a, w, alloc._on_table[s], c, eps) for s in range(256)]
        )
        # BVLS to 1e-14 and the plane's rounding: a few 1e-15 in J (1 N of residual is 1e-9)
        assert np.all(lower <= values + 1e-13), np.max(lower - values)
        assert np.all(upper >= values - 1e-13), np.min(upper - values)
        # the rank-deficient patterns' quadratic makes most lower bounds useful, not -inf
        assert np.all(np.isfinite(lower))


@pytest.mark.parametrize("profile_name", ["gfold", "paper"])
def test_pattern_bounds_and_daqp_branch_and_bound_agree_along_a_flight(
    request, profile_name
) -> None:
    # a sequence like consecutive ticks (slow drift, then jumps): the kept bounds decide most
    # ticks with one pattern QP; DAQP's branch and bound over the binaries is the reference
    profile = request.getfixturevalue(profile_name)
    c = {"gfold": 1e-6, "paper": 0.01}[profile_name]
    fast, a = make(profile, miqp_fuel_weight=c)
    reference, _ = make(profile, miqp_fuel_weight=c, pattern_bounds=False)
    base = random_wrenches(profile, a, seed=21, count=8)
    seq = [w0 + k * 0.02 * (w1 - w0) for w0, w1 in itertools.pairwise(base) for k in range(8)]
    solves = []
    for w in seq:
        r1, r2 = fast.solve(w), reference.solve(w)
        assert r1.success and r2.success
        assert r1.nodes == 0 and r2.nodes >= 1 and r2.qp_solves == 0
        c1, c2 = fast.objective(r1.thrust_n, w), reference.objective(r2.thrust_n, w)
        # DAQP's tolerances (1e-6 in x) let it be worse by a little, never better beyond rounding
        assert c1 == pytest.approx(c2, rel=1e-7, abs=1e-12)
        assert c1 <= c2 + 1e-13
        assert_allclose(profile.thrusters.clip.apply(r1.thrust_n), r1.thrust_n, rtol=0, atol=0)
        assert r1.residual_n == pytest.approx(wrench_residual_n(a, r1.thrust_n, w, 1.0), rel=1e-9)
        solves.append(r1.qp_solves)
    # the bounds leave a small part of the 256 pattern QPs per tick to solve (jumps included)
    assert sum(solves) < 0.1 * 256 * len(seq)


def test_a_pattern_qp_at_its_limit_hands_the_tick_to_daqp(gfold) -> None:
    alloc, a = make(gfold)
    limit_iterations(alloc, 1, 10000)
    w = a @ np.full(8, 3000.0) + np.array([900.0, -400.0, 0.0, 0.0, 0.0, 0.0])
    res = alloc.solve(w)
    assert res.success and res.nodes >= 1  # solved by the branch and bound
    best, _ = enumerate_optimum(gfold, a, w, alloc.fuel_weight, alloc.regularisation)
    assert alloc.objective(res.thrust_n, w) == pytest.approx(best, rel=1e-7, abs=1e-12)


def test_reset_returns_to_the_set_up_bounds(paper) -> None:
    # the bounds hold for any wrench, so keeping them is exact; reset makes an episode's answers
    # (among equal-cost patterns too) independent of the episodes flown before
    alloc, a = make(paper, miqp_fuel_weight=0.01)
    fresh, _ = make(paper, miqp_fuel_weight=0.01)
    ws = random_wrenches(paper, a, seed=8, count=6)
    for w in ws[::-1]:
        alloc.solve(w)
    alloc.reset()
    for w in ws:
        r1, r2 = alloc.solve(w), fresh.solve(w)
        assert_allclose(r1.thrust_n, r2.thrust_n, rtol=0, atol=0)
        assert r1.qp_solves == r2.qp_solves


def test_an_optimal_tick_returns_a_complete_result(gfold) -> None:
    # the fast path fills the frozen dataclass directly: every field, frozen as ever
    import dataclasses

    from lander_control.miqp_allocation import MiqpResult

    alloc, a = make(gfold)
    res = alloc.solve(a @ np.full(8, 2000.0))
    assert type(res) is MiqpResult and res.success and res.message == "optimal"
    assert res.status == 1 and res.nodes == 0 and res.iterations >= res.qp_solves >= 0
    assert set(vars(res)) == {f.name for f in dataclasses.fields(MiqpResult)}
    assert res.on.dtype == bool and tuple(res.on) == tuple(res.thrust_n > 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.success = False
