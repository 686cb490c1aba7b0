"""Benchmark of the guidance core on the Table 2 input sets (not a test; prints figures).

Sections (``--section``, default all):

search
    For each input set, with a fresh planner (nothing cached: "cold") and again with the planner
    kept from the previous set ("warm", as a long-lived service runs): first build (cvxpy
    construction plus first canonicalisation), median re-solve wall time beside the solver's
    own time, the whole t_f search, and the propellant at the optimal t_f beside the paper's
    fixed 13 s / 14 s.
resolve
    The warm fixed-time re-solve at the release plan's node count (15 nodes/s at the optimal
    t_f), from a new state each time (the release state moved by up to 1 m and 0.3 m/s), every
    solver path side by side: the calls are interleaved, so a load on the machine hits them all
    alike and the ratios to the reference (ECOS on cvxpy's compiled data, today's path) are the
    figures to compare.
rate
    The re-plan's node rate: fixed-time re-solves from states on the release plan (t_now = 0,
    2, ... s) at several node rates with the fast path (each uncapped, then the default rate
    with node caps, the default's first), against the reference at 15 nodes/s:
    wall time, propellant to go, path deviation (both paths evaluated every 1/60 s), the
    lowest point of the path between nodes and the thrust bounds between nodes.
replan
    The improved GNC's flights (the GNC that re-plans), re-planned every 0.5 s through
    ``PathService`` from the state of the path in force moved by tracking errors of two sizes,
    each answer taking over as in flight: the wall time, solves and planned propellant of the
    default re-plan beside its variants (the reference solvers, the search before, other
    search rules, solver orders, node rate, thrust room kept by the release plan); then the
    fixed-time re-solve at the flight's node counts from the same states, the product path and
    each solver alone on the same compiled data. Targets: re-plan p95 <= 20 ms, fixed-time
    re-solve p95 <= 5 ms. Ends with the two comparison tables in markdown.
flights
    The improved GNC's offline flights of the six input sets (lockstep, re-planning at 2 Hz),
    each re-plan timed where the guidance serves it: solves, wall and CPU time per re-plan,
    and the flight's propellant, touchdown speed and miss, in markdown too; each set flown
    with the default re-plan options and without their node cap, side by side.

Input sets 3-6 have the guidance inputs of sets 1-2 (wind does not enter the guidance), so the
resolve, rate and replan sections run sets 1 and 2 (resolve and rate: the paper's problem). One
throwaway solve of a small problem runs first so that imports and cvxpy's lazy module loading
are not charged to input set 1. Every
timing is wall-clock on whatever else the machine runs at the time: compare ratios within one
run, not figures across runs.

    PYTHONPATH=src python bench/bench_guidance.py [--section NAME] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from lander_guidance import Discretisation, GuidancePlanner, GuidanceProblem, Vehicle
from lander_guidance.replan import (
    FAST_SOLVER,
    REPLAN_SOLVER,
    FlightState,
    Replanner,
    ReplanOptions,
    SearchRule,
    ShorterTimes,
)
from lander_guidance.sampling import sample_path
from lander_guidance.socp import CANON_BACKEND, LandingSocp, SolverSettings, SolveStatus

PAPER_VEHICLE = Vehicle(728.28, 2427.6, 7282.8, 24276.0, 0.0015)
TABLE2 = [
    (1, (40.0, 40.0, 60.0), 13.0),
    (2, (40.0, 80.0, 100.0), 14.0),
    (3, (40.0, 40.0, 60.0), 13.0),
    (4, (40.0, 80.0, 100.0), 14.0),
    (5, (40.0, 40.0, 60.0), 13.0),
    (6, (40.0, 80.0, 100.0), 14.0),
]
#: the authors' implementation: a rebuilt problem per candidate t_f, N = 200 (paper-notes)
AUTHORS_S_PER_CANDIDATE = (2.3, 2.8)
#: the targets of the fast re-solve (milliseconds, p95 of wall time)
TARGET_RESOLVE_MS, TARGET_REPLAN_MS = 5.0, 20.0
RATES = (3.0, 4.0, 5.0, 7.5, 10.0, 15.0)
#: node caps compared at the re-plan's node rate (the first is the default's)
RATE_CAPS = (ReplanOptions().max_nodes, 17, 33)
DEFAULT_RATE_LABEL = f"{ReplanOptions().nodes_per_second:g}, <= {ReplanOptions().max_nodes}"
SAMPLE_HZ = 60.0


def problem_for(r0, t_f=None) -> GuidanceProblem:
    return GuidanceProblem(
        gravity_m_s2=np.array([0.0, 0.0, -9.81]),
        vehicle=PAPER_VEHICLE,
        initial_pos_m=np.array(r0),
        initial_vel_m_s=np.zeros(3),
        target_pos_m=np.array([-40.0, -10.0, -1.18]),
        time_of_flight_s=t_f,
    )


def warm_up() -> None:
    """One small solve, so imports and cvxpy's lazy loading are not charged to input set 1."""
    problem = replace(
        problem_for((40.0, 40.0, 60.0), t_f=12.0), discretisation=Discretisation(n_nodes=10)
    )
    GuidancePlanner().plan(problem)
    GuidancePlanner().plan(problem, replace(GuidancePlanner().options, solver=FAST_SOLVER))


def pct(values, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def ms(x: float) -> str:
    return f"{x * 1e3:.2f}"


def verdict(seconds: float, target_ms: float) -> str:
    return "met" if seconds * 1e3 <= target_ms else "NOT met"


# --------------------------------------------------------------------------------------------
# search
# --------------------------------------------------------------------------------------------


def run(planner: GuidancePlanner, r0) -> dict:
    before = {id(s) for s in planner.cached_problems}
    t0 = time.perf_counter()
    result = planner.plan(problem_for(r0))
    wall = time.perf_counter() - t0
    new = [s for s in planner.cached_problems if id(s) not in before]
    builds = {s.n_nodes: s.build_time_s + s.compile_time_s for s in new}
    by_n: dict[int, list] = {}
    for p in result.probes:
        by_n.setdefault(p.n_nodes, []).append(p)
    resolve = {}
    for n, probes in by_n.items():
        # a re-solve: not the first solve of a freshly built problem
        steady = probes[1:] if n in builds else probes
        if steady:
            resolve[n] = (
                statistics.median(p.wall_time_s for p in steady),
                statistics.median(p.solver_time_s for p in steady),
                len(probes),
            )
    return {"result": result, "wall": wall, "builds": builds, "resolve": resolve}


def section_search(repeat: int) -> None:
    print("== search: the whole t_f search, 15 nodes/s, probes at 40 nodes")
    print(f"(authors' implementation: {AUTHORS_S_PER_CANDIDATE[0]}-{AUTHORS_S_PER_CANDIDATE[1]} s "
          "per candidate t_f)\n")  # fmt: skip
    warm_planner = GuidancePlanner()
    for mode in ("cold", "warm"):
        print(f"-- {mode}: " + ("fresh planner per input set" if mode == "cold" else
                               "one planner kept across input sets"))  # fmt: skip
        for input_set, r0, paper_t_f in TABLE2:
            runs = []
            for _ in range(repeat):
                planner = GuidancePlanner() if mode == "cold" else warm_planner
                runs.append(run(planner, r0))
            best = min(runs, key=lambda r: r["wall"])
            res = best["result"]
            builds = ", ".join(
                f"N={n}: {t * 1e3:.1f} ms" for n, t in sorted(best["builds"].items())
            )
            resolve = "; ".join(
                f"N={n}: wall {w * 1e3:.2f} ms / solver {s * 1e3:.2f} ms ({w / s:.2f}x, {k} solves)"
                for n, (w, s, k) in sorted(best["resolve"].items())
            )
            print(f"table2-{input_set}: {res.status.label}, t_f {res.t_f_s:.3f} s, "
                  f"{res.n_nodes} nodes, propellant {res.fuel_kg:.2f} kg")  # fmt: skip
            print(f"  first build      {builds or 'none (cached)'}")
            print(f"  re-solve         {resolve}")
            print(f"  whole search     wall {best['wall']:.3f} s, solver {res.solver_time_s:.3f} s "
                  f"({best['wall'] / res.solver_time_s:.2f}x), {res.n_solves} solves")  # fmt: skip
            if mode == "cold":
                fixed = GuidancePlanner().plan(problem_for(r0, t_f=paper_t_f))
                print(f"  paper's t_f      {paper_t_f:.0f} s: propellant {fixed.fuel_kg:.2f} kg "
                      f"(optimum saves {fixed.fuel_kg - res.fuel_kg:.2f} kg)")  # fmt: skip
        print()


# --------------------------------------------------------------------------------------------
# resolve: every solver path side by side at the release plan's node count
# --------------------------------------------------------------------------------------------

REFERENCE = SolverSettings()  # ECOS on the compiled data, Clarabel fallback: today's path


def _direct(settings: SolverSettings):
    def solve(socp: LandingSocp, problem: GuidanceProblem, t_f: float) -> float:
        sol = socp.solve(problem, t_f, settings)
        if not sol.ok or sol.solver != settings.solvers[0]:
            raise RuntimeError(f"{settings.solvers[0]}: {sol.status.value} {sol.note}")
        return sol.fuel_kg

    return solve


def _via_cvxpy(name: str, **kwargs):
    import cvxpy as cp

    def solve(socp: LandingSocp, problem: GuidanceProblem, t_f: float) -> float:
        socp.set_parameters(problem, t_f)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            socp.problem.solve(solver=name, canon_backend=CANON_BACKEND, **kwargs)
        if socp.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"{name} via cvxpy: {socp.problem.status}")
        z = socp._vars["z"].value
        return float(problem.vehicle.wet_mass_kg * (1.0 - np.exp(z[-1])))

    return solve


#: label, solve function, whether it shares the reference's LandingSocp
VARIANTS = [
    ("ECOS, compiled data (reference)", _direct(REFERENCE)),
    ("QOCO, compiled data, setup kept", _direct(FAST_SOLVER)),
    ("ECOS via cvxpy", _via_cvxpy("ECOS", max_iters=200, abstol=1e-7, reltol=1e-7, feastol=1e-7)),
    ("QOCO via cvxpy (new setup each solve)", _via_cvxpy("QOCO", abstol=1e-7, reltol=1e-7)),
    (
        "Clarabel via cvxpy",
        _via_cvxpy("CLARABEL", tol_gap_abs=1e-7, tol_gap_rel=1e-7, tol_feas=1e-7),
    ),
]


def perturbed_states(problem: GuidanceProblem, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield replace(
            problem,
            initial_pos_m=problem.initial_pos_m + rng.uniform(-1.0, 1.0, 3),
            initial_vel_m_s=problem.initial_vel_m_s + rng.uniform(-0.3, 0.3, 3),
        )


def section_resolve(repeat: int) -> dict:
    print("== resolve: warm fixed-time re-solve at the release plan's node count (15 nodes/s),")
    print("   a new state per solve, solver paths interleaved; p50 / p95 wall in ms, ratio to the")
    print("   reference's p50 / p95\n")
    worst_fast_p95 = 0.0
    for input_set, r0, _ in TABLE2[:2]:
        release = GuidancePlanner().plan(problem_for(r0))
        t_f, n = release.t_f_s, release.n_nodes
        socps = [LandingSocp(n) for _ in VARIANTS]
        base = problem_for(r0)
        for socp, (_, solve) in zip(socps, VARIANTS, strict=True):
            solve(socp, base, t_f)  # first solve: compile and set up, not timed
        walls = [[] for _ in VARIANTS]
        fuel = [[] for _ in VARIANTS]
        for problem in perturbed_states(base, 30 * repeat, seed=input_set):
            for i, (socp, (_, solve)) in enumerate(zip(socps, VARIANTS, strict=True)):
                t0 = time.perf_counter()
                fuel[i].append(solve(socp, problem, t_f))
                walls[i].append(time.perf_counter() - t0)
        print(f"table2-{input_set}: t_f {t_f:.3f} s, N = {n} nodes, {len(walls[0])} states")
        ref50, ref95 = pct(walls[0], 50), pct(walls[0], 95)
        for i, (label, _) in enumerate(VARIANTS):
            p50, p95 = pct(walls[i], 50), pct(walls[i], 95)
            dfuel = np.max(np.abs(np.array(fuel[i]) - fuel[0]) / np.array(fuel[0]))
            print(f"  {label:40s} {ms(p50):>7s} / {ms(p95):>7s} ms   {p50 / ref50:5.2f}x / "
                  f"{p95 / ref95:5.2f}x   fuel vs reference {dfuel:.1e} rel")  # fmt: skip
        worst_fast_p95 = max(worst_fast_p95, pct(walls[1], 95))
    print(f"\nfast path (QOCO, setup kept) p95 at 15 nodes/s: {ms(worst_fast_p95)} ms; target "
          f"{TARGET_RESOLVE_MS:g} ms: {verdict(worst_fast_p95, TARGET_RESOLVE_MS)}\n")  # fmt: skip
    return {"resolve_15_p95_s": worst_fast_p95}


# --------------------------------------------------------------------------------------------
# rate: the re-plan's node rate against 15 nodes/s
# --------------------------------------------------------------------------------------------


def _state_at(path, k: int) -> FlightState:
    return FlightState(path.pos_world_m[k], path.vel_world_m_s[k], float(path.mass_kg[k]))


def _thrust_excess(sample, veh: Vehicle) -> float:
    """Largest relative excursion of the thrust norm outside [rho_1, rho_2] between nodes."""
    thrust = sample.mass_kg * np.linalg.norm(sample.accel_thrust_m_s2, axis=1)
    below = np.max((veh.thrust_min_n - thrust) / veh.thrust_min_n)
    above = np.max((thrust - veh.thrust_max_n) / veh.thrust_max_n)
    return max(float(below), float(above), 0.0)


def section_rate(repeat: int) -> dict:
    print("== rate: fixed-time re-solves from states on the release plan (every 0.5 s), fast path")
    print("   at each node rate, against the reference path at 15 nodes/s from the same state with")
    print("   the same time to go. lands: how many of them land in the time left (the release plan")
    print(
        "   rides the thrust bound, so a coarser grid can move the shortest landing time past it);"
    )
    print("   fuel: propellant to go minus the reference's, worst case; dev: largest position")
    print("   difference of the two paths, both evaluated every 1/60 s; floor: lowest point above")
    print("   the landing altitude between nodes; thrust: largest relative excursion of the thrust")
    print("   norm outside [rho_1, rho_2] between nodes (0 at the nodes by construction)\n")
    out = {}
    for input_set, r0, _ in TABLE2[:2]:
        problem = problem_for(r0)
        release = GuidancePlanner().plan(problem)
        path = release.path
        reference = Replanner(problem, ReplanOptions(
            nodes_per_second=15.0, node_count_step=1, min_nodes=3, max_nodes=None,
            solver=REFERENCE))  # fmt: skip
        planners = {label: Replanner(problem, opts) for label, opts in _rate_variants().items()}
        for rp in planners.values():
            rp.prepare(path.t_f_s)
        dt = path.t_s[1]
        ks = [int(round(t / dt)) for t in np.arange(0.0, path.t_f_s - 0.5, 0.5)]
        refs = {}
        for k in ks:
            t_go = path.t_f_s - path.t_s[k]
            refs[k] = reference.resolve(_state_at(path, k), t_go)
            if not refs[k].ok:
                raise RuntimeError(f"reference from t = {path.t_s[k]:.2f} s: {refs[k].reason}")
        print(f"table2-{input_set}: release t_f {path.t_f_s:.3f} s, {len(ks)} states")
        head = (
            ("nodes/s", 12),
            ("N", 9),
            ("lands", 6),
            ("p50 ms", 7),
            ("p95 ms", 7),
            ("landed", 7),
        )
        head += ("fuel kg", 8), ("fuel %", 7), ("dev m", 6), ("floor m", 8), ("thrust", 7)
        print("  " + " ".join(f"{label:>{width}s}" for label, width in head))
        for label, rp in planners.items():
            walls, dfuel, dfuel_rel, dev, floor, thrust, counts = [], [], [], [], [], [], []
            landed_walls = []  # the states that land: what the re-solve target is about
            landed = 0
            for rep in range(repeat * 2):
                for k in ks:
                    t_go = path.t_f_s - path.t_s[k]
                    res = rp.resolve(_state_at(path, k), t_go)
                    walls.append(res.solve_time_s)
                    if res.ok and res.status.label == "optimal":
                        landed_walls.append(res.solve_time_s)
                    if rep:
                        continue
                    counts.append(rp.options.node_count(t_go))
                    if not res.ok or res.status.label != "optimal":
                        continue
                    landed += 1
                    ref = refs[k]
                    dfuel.append(res.fuel_kg - ref.fuel_kg)
                    dfuel_rel.append((res.fuel_kg - ref.fuel_kg) / ref.fuel_kg)
                    grid = np.arange(0.0, t_go, 1.0 / SAMPLE_HZ)
                    a, b = sample_path(res.path, grid), sample_path(ref.path, grid)
                    dev.append(np.max(np.linalg.norm(a.pos_world_m - b.pos_world_m, axis=1)))
                    floor.append(np.min(a.pos_world_m[:, 2]) - problem.target_pos_m[2])
                    thrust.append(_thrust_excess(a, PAPER_VEHICLE))
            worst = int(np.argmax(np.abs(dfuel)))
            print(f"  {label:>12s} {min(counts):>4d}-{max(counts):<4d} {landed:>3d}/{len(ks):<2d} "
                  f"{ms(pct(walls, 50)):>7s} {ms(pct(walls, 95)):>7s} "
                  f"{ms(pct(landed_walls, 95)):>7s} {dfuel[worst]:+8.3f} "
                  f"{100 * dfuel_rel[worst]:+7.3f} {max(dev):6.3f} {min(floor):+8.3f} "
                  f"{max(thrust):7.4f}")  # fmt: skip
            cell = out.setdefault(label, {"landed": 0, "states": 0, "fuel": [], "fuel_rel": [],
                                          "dev": [], "p50": [], "p95": [], "thrust": [],
                                          "floor": [], "counts": []})  # fmt: skip
            cell["landed"] += landed
            cell["states"] += len(ks)
            cell["fuel"].append(dfuel[worst])
            cell["fuel_rel"].append(dfuel_rel[worst])
            cell["dev"].append(max(dev))
            cell["p50"].append(pct(walls, 50))
            cell["p95"].append(pct(landed_walls, 95))
            cell["thrust"].append(max(thrust))
            cell["floor"].append(min(floor))
            cell["counts"] += counts
        print()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"summary (markdown; worst of the {len(TABLE2[:2])} sets; p50 over every state, p95 over "
          f"those that land; load average now {load:.2f}):\n")  # fmt: skip
    print(
        "| nodes/s | nodes | states that land in the time left | propellant vs 15 nodes/s, "
        "worst | path difference | p50 ms | p95 ms, landed | thrust outside its bounds "
        "between nodes |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, c in out.items():
        worst = int(np.argmax(np.abs(c["fuel"])))
        name = f"**{label}**" if label == DEFAULT_RATE_LABEL else label
        print(
            f"| {name} | {min(c['counts'])}-{max(c['counts'])} | {c['landed']} / "
            f"{c['states']} | {c['fuel'][worst]:+.2f} kg ({100 * c['fuel_rel'][worst]:+.3f} %) "
            f"| {max(c['dev']):.2f} m | {ms(min(c['p50']))}-{ms(max(c['p50']))} | "
            f"{ms(min(c['p95']))}-{ms(max(c['p95']))} | {100 * max(c['thrust']):.2f} % |"
        )
    lowest = min(min(c["floor"]) for c in out.values())
    print(
        f"\nlowest point between nodes above the landing altitude, every variant: {lowest:+.3f} m"
    )
    worst95 = max(out[DEFAULT_RATE_LABEL]["p95"])
    print(f"fixed-time re-solve p95 at the re-plan's node rate ({DEFAULT_RATE_LABEL}), states "
          f"that land: {ms(worst95)} ms; target {TARGET_RESOLVE_MS:g} ms: "
          f"{verdict(worst95, TARGET_RESOLVE_MS)}\n")  # fmt: skip
    return {"rate_p95_s": {label: max(c["p95"]) for label, c in out.items()}}


def _rate_variants() -> dict[str, ReplanOptions]:
    """The node rates compared, each without a node cap, then the re-plan's default (its rate
    with its cap) and the rate with other caps."""
    default = ReplanOptions()
    out = {f"{rate:g}": replace(default, nodes_per_second=rate, max_nodes=None) for rate in RATES}
    for cap in RATE_CAPS:
        out[f"{default.nodes_per_second:g}, <= {cap}"] = replace(default, max_nodes=cap)
    return out


# --------------------------------------------------------------------------------------------
# replan: the improved GNC's flights, re-planned every 0.5 s
# --------------------------------------------------------------------------------------------

#: the flights whose re-plans are measured: one per release point (the wind does not enter the
#: guidance); the improved GNC (the one that re-plans) on the scenario's vehicle profile
FLIGHT_SETS = ("table2-1", "table2-2")
#: state errors at a re-plan, against the path in force (uniform per axis, m and m/s): the
#: offline flights' tracking (RMSE against the path in force 0.011-0.018 m and 0.04 m/s), and
#: the worst seen in the graph
ERROR_LEVELS = {"offline": (0.02, 0.05), "graph": (0.3, 0.1)}
REPLAN_PERIOD_S = 0.5


def improved_problem(set_name: str) -> GuidanceProblem:
    """The guidance problem the improved GNC flies for an input set (its constraints, margin,
    terminal descent and searched time of flight, the scenario's profile)."""
    from lander_control.gnc import load_gnc
    from lander_guidance.problem import problem_for

    scenario, _, _ = load_gnc("improved").flown(set_name)
    problem, _ = problem_for(scenario)
    return problem.check()


def _fly_chain(service, problem, release, draws):
    """One flight's re-plans: every REPLAN_PERIOD_S the state of the path in force, moved by
    the next of ``draws``, re-planned by ``service``; an answer that lands takes over. Yields
    (request, served) per re-plan; a request is (state, time to go, thrust flown)."""
    from lander_guidance.replan import MIN_TIME_TO_GATE_S

    descent = problem.terminal_descent.duration_s if problem.terminal_descent else 0.0
    path, start = release.path, 0.0
    for k, (dpos, dvel) in enumerate(draws):
        t = REPLAN_PERIOD_S * (k + 1)
        t_go = path.t_f_s - (t - start)
        if t_go - descent < MIN_TIME_TO_GATE_S + 1.0:  # the controller's gate margin: 1 s
            return
        s = sample_path(path, [t - start])
        state = FlightState(s.pos_world_m[0] + dpos, s.vel_world_m_s[0] + dvel,
                            float(s.mass_kg[0]))  # fmt: skip
        thrust = s.accel_thrust_m_s2[0]
        served = service.replan(problem, state, t_go, thrust)
        yield (state, t_go, thrust), served
        if served.result.ok and served.result.path is not None:
            path, start = served.result.path, t


#: variants whose release plan keeps thrust room: its upper thrust bound this fraction of the
#: rated one (the re-plans may use all of it)
THRUST_ROOM = {"release at 0.95 rho_2": 0.95}


def _margin_room(problem: GuidanceProblem) -> str:
    """What giving back half of the GNC's thrust margin would change: the plan's bounds."""
    margin = problem.constraints.thrust_margin
    half = replace(problem, constraints=replace(problem.constraints, thrust_margin=margin / 2))
    lo, hi = problem.plan_thrust_bounds_n()
    lo2, hi2 = half.plan_thrust_bounds_n()
    rated = (problem.vehicle.thrust_min_n, problem.vehicle.thrust_max_n)
    return (
        f"plan thrust bounds with thrust_margin {margin:g}: {lo:.0f}-{hi:.0f} N; with "
        f"{margin / 2:g}: {lo2:.0f}-{hi2:.0f} N; rated {rated[0]:.0f}-{rated[1]:.0f} N"
        + (" (the margin leaves no room to give back)" if (lo, hi) == (lo2, hi2) else "")
    )


def _replan_variants(opts: ReplanOptions) -> dict[str, ReplanOptions]:
    from lander_guidance.replan import CERTIFY_SOLVER

    # the search before: golden section around the time left, 0.15 s extension steps, 5 solves
    previous = replace(opts, search_rule=SearchRule.GOLDEN, search_half_width_s=0.3,
                       search_extend_step_s=0.15, search_probes=5)  # fmt: skip
    return {
        "default": opts,
        "reference solvers": replace(
            opts, solver=REFERENCE, certify_solver=REFERENCE, probe_solver=REFERENCE
        ),  # fmt: skip
        "previous search": previous,
        "previous, ref. solvers": replace(previous, solver=REFERENCE, certify_solver=REFERENCE),
        "probes to ECOS": replace(opts, probe_solver=CERTIFY_SOLVER),
        "probes QOCO+ECOS": replace(opts, probe_solver=REPLAN_SOLVER),
        "no shorter times": replace(opts, shorter_times=ShorterTimes.NEVER),
        "shorter times always": replace(opts, shorter_times=ShorterTimes.ALWAYS),
        "extension from 0.05 s": replace(opts, search_extend_step_s=0.05),
        "4 nodes/s": replace(opts, nodes_per_second=4.0),
        "no node cap": replace(opts, max_nodes=None),
        "at most 17 nodes": replace(opts, max_nodes=17),
        **{key: opts for key in THRUST_ROOM},
    }


def section_replan(repeat: int) -> dict:
    from lander_guidance.replan import PathService

    opts = ReplanOptions()
    variants = _replan_variants(opts)
    print("== replan: the improved GNC's flights (table2-1 and table2-2, profile of the scenario),")
    print(f"   re-planned every {REPLAN_PERIOD_S:g} s through PathService (to the gate, descent")
    print("   appended) from the state of the path in force moved by a uniform error per axis;")
    print("   an answer that lands takes over, as in flight. Each variant flies its own chain of")
    print("   re-plans with the same errors, the variants interleaved. Default: the time left")
    print("   kept when it lands (shorter times tried at the first re-plan of a flight and after")
    print(f"   one that lengthened the time), else +{opts.search_extend_step_s:g} s, steps "
          f"x{opts.search_extend_growth:g}, at most {opts.search_probes} solves, probes to QOCO "
          "alone.")  # fmt: skip
    print("   kept: re-plans whose first probe (the time left) landed; solves: per re-plan;")
    print("   fuel: the whole flight's planned propellant (release to touchdown, the last path")
    print("   in force) minus the default's\n")
    worst = {"replan": 0.0, "resolve": 0.0}
    chains_for_resolve = {}
    rows = {k: [] for k in variants}  # per variant, one dict per (set, error level)
    for set_name in FLIGHT_SETS:
        problem = improved_problem(set_name)
        planner = GuidancePlanner()
        services = {k: PathService(planner, v) for k, v in variants.items()}
        t0 = time.perf_counter()
        release = services["default"].plan(problem, prepare_replan=True).result
        t_prep = time.perf_counter() - t0
        releases = {}
        for key, service in services.items():
            if key in THRUST_ROOM:  # the release plan keeps thrust room under the rated bound
                veh = problem.vehicle
                low = replace(veh, thrust_max_n=THRUST_ROOM[key] * veh.thrust_max_n)
                releases[key] = service.plan(replace(problem, vehicle=low)).result
                service._replanner(problem).prepare(release.t_f_s)
            else:
                releases[key] = release
                if key != "default":
                    service.plan(problem, prepare_replan=True)
        print(f"{set_name}: {_margin_room(problem)}")
        for level, (e_pos, e_vel) in ERROR_LEVELS.items():
            rng = np.random.default_rng(7)
            n_draws = int(release.t_f_s / REPLAN_PERIOD_S) + 1
            walls = {k: [] for k in variants}
            cpus = {k: [] for k in variants}
            solves = {k: [] for k in variants}
            kept = {k: 0 for k in variants}
            failed = {k: 0 for k in variants}
            final_fuel = {k: [] for k in variants}
            requests = []
            for rep in range(repeat):
                draws = [(rng.uniform(-e_pos, e_pos, 3), rng.uniform(-e_vel, e_vel, 3))
                         for _ in range(n_draws)]  # fmt: skip
                chains = {k: _fly_chain(s, problem, releases[k], draws)
                          for k, s in services.items()}  # fmt: skip
                last = {k: releases[k] for k in variants}
                active = dict(chains)
                while active:
                    for key in list(active):
                        try:
                            request, served = next(active[key])
                        except StopIteration:
                            del active[key]
                            continue
                        res = served.result
                        walls[key].append(res.solve_time_s)
                        cpus[key].append(served.cpu_time_s)
                        solves[key].append(len(res.probes))
                        kept[key] += bool(res.probes) and (
                            SolveStatus(res.probes[0].status) is SolveStatus.OPTIMAL
                        )
                        if res.ok and res.path is not None:
                            last[key] = res
                        else:
                            failed[key] += 1
                        if key == "default" and rep == 0:
                            requests.append(request)
                for key, res in last.items():
                    # planned propellant of the flight: the release mass minus the planned final
                    # mass of the last path in force
                    final_fuel[key].append(release.path.mass_kg[0] - res.path.mass_kg[-1])
            chains_for_resolve[(set_name, level)] = (problem, requests)
            count = len(walls["default"])
            print(f"{set_name}, errors {level} (+-{e_pos:g} m, +-{e_vel:g} m/s): {count} re-plans;"
                  f" release t_f {release.t_f_s:.2f} s, prepared in {t_prep:.2f} s")  # fmt: skip
            ref95 = pct(walls["reference solvers"], 95)
            f0 = np.array(final_fuel["default"])
            for key in variants:
                w, c = walls[key], cpus[key]
                dfuel = np.mean(np.array(final_fuel[key]) - f0)
                print(f"  {key:22s} wall p50 {ms(pct(w, 50)):>6s} p95 {ms(pct(w, 95)):>6s} max "
                      f"{ms(max(w)):>6s} ms ({pct(w, 95) / ref95:4.2f}x ref p95); CPU mean "
                      f"{ms(np.mean(c)):>6s} ms; kept {kept[key]:>3d}/{len(w)}; "
                      f"{np.mean(solves[key]):.2f} solves; failed {failed[key]}; fuel "
                      f"{dfuel:+6.2f} kg")  # fmt: skip
                rows[key].append({
                    "p50": 1e3 * pct(w, 50), "p95": 1e3 * pct(w, 95),
                    "ratio": pct(w, 95) / ref95, "solves": float(np.mean(solves[key])),
                    "kept": 100.0 * kept[key] / len(w), "fuel": float(dfuel),
                })  # fmt: skip
            worst["replan"] = max(worst["replan"], pct(walls["default"], 95))
            print()
    worst["resolve"], resolve_rows = section_flight_resolve(chains_for_resolve, repeat)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"summary (markdown; each cell the range over {len(FLIGHT_SETS)} flights x "
          f"{len(ERROR_LEVELS)} error levels, {repeat} chain(s) each; load average now "
          f"{load:.2f} on {os.cpu_count()} cores):\n")  # fmt: skip
    print(
        "| re-plan variant | wall p50 ms | wall p95 ms | p95 / reference's | solves per re-plan "
        "| time left landed | flight's planned propellant vs default |"
    )
    print("|---|---|---|---|---|---|---|")
    for key, cells in rows.items():
        print(
            f"| {key} | {_span(cells, 'p50', '.1f')} | {_span(cells, 'p95', '.1f')} | "
            f"{_span(cells, 'ratio', '.2f')}x | {_span(cells, 'solves', '.2f')} | "
            f"{_span(cells, 'kept', '.0f')} % | {_span(cells, 'fuel', '+.1f')} kg |"
        )
    print()
    print(
        "| fixed-time re-solve at the flight's node counts | p50 ms | p95 ms | p50 / "
        "reference's | solved | iterations p50 / max | objective vs ECOS |"
    )
    print("|---|---|---|---|---|---|---|")
    for key, cells in resolve_rows.items():
        iters = (f"{_span(cells, 'it50', '.0f')} / {_span(cells, 'itmax', '.0f')}"
                 if "it50" in cells[0] else "")  # fmt: skip
        solved = f"{_span(cells, 'solved', '.0f')} %" if "solved" in cells[0] else ""
        drift = f"{max(c['drift'] for c in cells):.0e}" if "drift" in cells[0] else ""
        print(
            f"| {key} | {_span(cells, 'p50', '.1f')} | {_span(cells, 'p95', '.1f')} | "
            f"{_span(cells, 'ratio', '.2f')}x | {solved} | {iters} | {drift} |"
        )
    print()
    print(f"re-plan (default options) wall p95 over the improved GNC's flights: "
          f"{ms(worst['replan'])} ms; target {TARGET_REPLAN_MS:g} ms: "
          f"{verdict(worst['replan'], TARGET_REPLAN_MS)}")  # fmt: skip
    print(f"fixed-time re-solve at the flight's node counts (default solvers, states that land) "
          f"wall p95: {ms(worst['resolve'])} ms; target {TARGET_RESOLVE_MS:g} ms: "
          f"{verdict(worst['resolve'], TARGET_RESOLVE_MS)}\n")  # fmt: skip
    return worst


def _span(cells: list[dict], key: str, fmt: str) -> str:
    """The range of ``key`` over ``cells`` ("a-b", or "a" when equal at that precision)."""
    lo, hi = min(c[key] for c in cells), max(c[key] for c in cells)
    a, b = format(lo, fmt), format(hi, fmt)
    return a if a == b else f"{a} to {b}" if lo < 0 or "+" in fmt else f"{a}-{b}"


def _resolve_solvers():
    """Solver paths for the fixed-time re-solve on the same compiled data, by label."""
    import clarabel
    import ecos
    import qoco
    import scipy.sparse as sp

    from lander_guidance import qoco_direct

    def ecos_run(d, dims, keep):
        sol = ecos.solve(d.c, d.g, d.h, dims, d.a, d.b, verbose=False, max_iters=200,
                         abstol=1e-7, reltol=1e-7, feastol=1e-7)  # fmt: skip
        flag = sol["info"]["exitFlag"]
        return flag in (0, 10), sol["info"]["iter"], (d.c @ sol["x"]) if flag in (0, 10) else None

    def qoco_run(reg, tol):
        def run(d, dims, keep):
            if "solver" not in keep:
                q = np.asarray(dims["q"], dtype=np.int32)
                keep["solver"] = solver = qoco.QOCO()
                solver.setup(d.c.size, d.g.shape[0], d.a.shape[0], None, d.c, d.a, d.b, d.g,
                             d.h, dims["l"], int(q.size), q, verbose=0, max_iters=40,
                             abstol=tol, reltol=tol, max_ir_iters=0,
                             kkt_static_reg_P=reg)  # fmt: skip
            solver = keep["solver"]
            solver.update_vector_data(c=d.c, b=d.b, h=d.h)
            solver.update_matrix_data(A=d.a.data, G=d.g.data)
            res = solver.solve()
            status, _ = qoco_direct.qoco_status(res, 1e-6)
            ok = status == "optimal" and not keep["program"].check(d, res, 1e-6)
            return ok, res.iters, (d.c @ np.asarray(res.x)) if ok else None

        return run

    def clarabel_run(d, dims, keep):
        a = sp.vstack([d.a, d.g]).tocsc()
        b = np.concatenate([d.b, d.h])
        if "solver" not in keep:
            cones = [clarabel.ZeroConeT(d.a.shape[0]), clarabel.NonnegativeConeT(dims["l"])]
            cones += [clarabel.SecondOrderConeT(k) for k in dims["q"]]
            st = clarabel.DefaultSettings()
            st.verbose, st.presolve_enable, st.input_sparse_dropzeros = False, False, False
            st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-7
            st.max_iter = 200
            keep["solver"] = clarabel.DefaultSolver(sp.csc_matrix((d.c.size, d.c.size)), d.c,
                                                    a, b, cones, st)  # fmt: skip
        else:
            keep["solver"].update(q=d.c, b=b, A=a.data)
        res = keep["solver"].solve()
        ok = str(res.status) == "Solved"
        return ok, res.iterations, res.obj_val if ok else None

    return {
        "ECOS (reference)": ecos_run,
        f"QOCO, static reg {qoco_direct.STATIC_REG_P:g} (default)": qoco_run(
            qoco_direct.STATIC_REG_P, 1e-7),
        "QOCO, static reg 1e-13 (QOCO's)": qoco_run(1e-13, 1e-7),
        f"QOCO, reg {qoco_direct.STATIC_REG_P:g}, tol 1e-6": qoco_run(qoco_direct.STATIC_REG_P,
                                                                       1e-6),
        "Clarabel, setup kept": clarabel_run,
    }  # fmt: skip


def section_flight_resolve(chains, repeat: int) -> float:
    """The fixed-time re-solve (time to go: the time left, to the gate) from the states of the
    default chains, at the flight's node counts: the product path (Replanner.resolve, default
    and reference solvers) and each solver on the same compiled data."""
    from lander_guidance import flyable
    from lander_guidance.qoco_direct import QocoDirect
    from lander_guidance.socp import Objective

    print("== resolve at the flight's node counts: the fixed-time re-solve with the time left")
    print("   (to the gate) from the states of the default chains above; Replanner.resolve with")
    print("   the default and the reference solvers, then each solver alone on the same compiled")
    print("   data (setup kept where the solver allows it). Wall ms over the states that land")
    print("   (every solver agreeing), p50 / p95; iterations p50 / max; objective vs ECOS\n")
    solvers = _resolve_solvers()
    worst = 0.0
    pooled: dict[str, list[float]] = {}  # every state that lands, all cells together
    rows: dict[str, list[dict]] = {}
    for (set_name, level), (problem, requests) in chains.items():
        gate = flyable.socp_problem(replace(problem, time_of_flight_s=None))
        descent = problem.terminal_descent.duration_s
        planner = GuidancePlanner()
        fast = Replanner(gate, ReplanOptions(), planner)
        ref = Replanner(gate, replace(ReplanOptions(), solver=REFERENCE), planner)
        fast.prepare(requests[0][1] - descent)
        walls = {"Replanner.resolve, default": [], "Replanner.resolve, reference": []}
        walls.update({k: [] for k in solvers})
        iters = {k: [] for k in solvers}
        drift = {k: 0.0 for k in solvers}
        counts, lands, total = [], 0, 0
        keeps = {}
        for _ in range(repeat):
            for state, t_go, thrust in requests:
                t_gate = t_go - descent
                total += 1
                a = fast.resolve(state, t_gate, thrust)
                b = ref.resolve(state, t_gate, thrust)
                if not (a.ok and b.ok and a.status.label == "optimal"):
                    continue
                lands += 1
                walls["Replanner.resolve, default"].append(a.solve_time_s)
                walls["Replanner.resolve, reference"].append(b.solve_time_s)
                n = fast.options.node_count(t_gate)
                counts.append(n)
                run_problem, _ = fast._problem_at(state, t_gate, thrust)
                socp = planner.socp(n, Objective.MIN_FUEL, fast.optional)
                socp.set_parameters(run_problem, t_gate)
                if n not in keeps:
                    program = QocoDirect(socp.problem, CANON_BACKEND)
                    keeps[n] = {k: {"program": program} for k in solvers}
                    keeps[n]["_program"] = program
                d = keeps[n]["_program"].fill()
                dims = keeps[n]["_program"].dims
                objs = {}
                for key, run in solvers.items():
                    t0 = time.perf_counter()
                    ok, it, obj = run(d, dims, keeps[n][key])
                    walls[key].append(time.perf_counter() - t0)
                    iters[key].append(it if ok else -1)
                    objs[key] = obj
                ref_obj = objs["ECOS (reference)"]
                for key, obj in objs.items():
                    if obj is not None and ref_obj is not None:
                        drift[key] = max(drift[key], abs(obj - ref_obj) / abs(ref_obj))
        print(f"{set_name}, errors {level}: {lands} of {total} states land in the time left, "
              f"N = {min(counts)}-{max(counts)} nodes")  # fmt: skip
        ref50 = pct(walls["Replanner.resolve, reference"], 50)
        for key, w in walls.items():
            extra = ""
            if key in iters:
                good = [i for i in iters[key] if i >= 0]
                extra = (f"; {len(good)}/{len(w)} solved, iterations {np.median(good):.0f} / "
                         f"{max(good)}, objective {drift[key]:.1e} rel")  # fmt: skip
            print(f"  {key:38s} {ms(pct(w, 50)):>6s} / {ms(pct(w, 95)):>6s} ms "
                  f"({pct(w, 50) / ref50:4.2f}x ref p50){extra}")  # fmt: skip
            cell = {"p50": 1e3 * pct(w, 50), "p95": 1e3 * pct(w, 95),
                    "ratio": pct(w, 50) / ref50}  # fmt: skip
            if key in iters:
                cell.update(it50=float(np.median(good)), itmax=float(max(good)),
                            solved=100.0 * len(good) / len(w), drift=drift[key])  # fmt: skip
            rows.setdefault(key, []).append(cell)
            pooled.setdefault(key, []).extend(w)
        worst = max(worst, pct(walls["Replanner.resolve, default"], 95))
        print()
    for key in ("Replanner.resolve, default", *[k for k in pooled if k.endswith("(default)")]):
        w = pooled[key]
        if w:
            print(f"{key}, all {len(w)} states that land together: p50 {ms(pct(w, 50))} p95 "
                  f"{ms(pct(w, 95))} ms")  # fmt: skip
    print()
    return worst, rows


# --------------------------------------------------------------------------------------------
# flights: the re-plans of the improved GNC's offline flights, as flown
# --------------------------------------------------------------------------------------------


def section_flights(repeat: int) -> dict:
    """Each input set flown offline by the improved GNC (lockstep, re-planning at its 2 Hz),
    every re-plan timed where the guidance serves it (``PathService.replan``)."""
    from lander_bringup.offline import fly
    from lander_control.gnc import load_gnc
    from lander_guidance.replan import PathService

    class Timed(PathService):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self.served = []

        def replan(self, problem, state, time_to_go_s, thrust_accel_m_s2=None):
            served = super().replan(problem, state, time_to_go_s, thrust_accel_m_s2)
            self.served.append(served)
            return served

    print("== flights: the improved GNC's offline flights (lockstep, re-plans at 2 Hz), each")
    print("   re-plan timed where the guidance serves it; kept: the time left landed (one")
    print("   solve); CPU: process time of the request, as the summary's replan_cpu_*; each set")
    print("   flown with the default options and without the node cap, one after the other\n")
    gnc = load_gnc("improved")
    variants = {"default": ReplanOptions(), "no node cap": replace(ReplanOptions(), max_nodes=None)}
    rows = []
    walls_all = {key: [] for key in variants}
    cpus_all = {key: [] for key in variants}
    for k in range(1, 7):
        scenario, profile, config = gnc.flown(f"table2-{k}")
        for _ in range(repeat):
            for key, options in variants.items():
                planner = GuidancePlanner()
                service = Timed(planner, options)
                flown = fly(scenario, profile, control=config, planner=planner, service=service)
                summary = flown.summary()
                walls = [s.result.solve_time_s for s in service.served]
                cpus = [s.cpu_time_s for s in service.served]
                solves = [len(s.result.probes) for s in service.served]
                kept = sum(
                    bool(s.result.probes)
                    and SolveStatus(s.result.probes[0].status) is SolveStatus.OPTIMAL
                    for s in service.served
                )
                walls_all[key] += walls
                cpus_all[key] += cpus
                row = {
                    "set": scenario.name, "variant": key, "outcome": summary.get("outcome", "?"),
                    "replans": len(walls), "kept": kept, "solves": float(np.mean(solves)),
                    "p50": 1e3 * pct(walls, 50), "p95": 1e3 * pct(walls, 95),
                    "max": 1e3 * max(walls), "cpu50": 1e3 * pct(cpus, 50),
                    "cpu95": 1e3 * pct(cpus, 95), "fuel": summary["fuel_used_kg"],
                    "speed": summary["touchdown_speed_m_s"],
                    "miss": summary["miss_horizontal_m"],
                }  # fmt: skip
                rows.append(row)
                print(f"{row['set']}, {key}: {row['outcome']}, {row['replans']} re-plans, kept "
                      f"{row['kept']}, {row['solves']:.2f} solves; wall p50 {row['p50']:.1f} "
                      f"p95 {row['p95']:.1f} max {row['max']:.1f} ms; CPU p50 "
                      f"{row['cpu50']:.1f} p95 {row['cpu95']:.1f} ms; propellant "
                      f"{row['fuel']:.1f} kg, touchdown {row['speed']:.3f} m/s, miss "
                      f"{row['miss']:.3f} m")  # fmt: skip
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print()
    for key in variants:
        w, c = walls_all[key], cpus_all[key]
        print(f"{key}: all {len(w)} re-plans: wall p50 {ms(pct(w, 50))} p95 {ms(pct(w, 95))} "
              f"ms, CPU p50 {ms(pct(c, 50))} p95 {ms(pct(c, 95))} ms; target (wall p95) "
              f"{TARGET_REPLAN_MS:g} ms: {verdict(pct(w, 95), TARGET_REPLAN_MS)}")  # fmt: skip
    ratio = pct(walls_all["default"], 95) / pct(walls_all["no node cap"], 95)
    print(f"wall p95, default / no node cap: {ratio:.2f}x; load average now {load:.2f}\n")
    print(
        "| input set | re-plan options | re-plans | time left kept | solves per re-plan | wall "
        "p50 / p95 / max ms | CPU p50 / p95 ms | propellant used | touchdown speed | miss "
        "(horizontal) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['set']} | {r['variant']} | {r['replans']} | {r['kept']} | "
            f"{r['solves']:.2f} | {r['p50']:.1f} / {r['p95']:.1f} / {r['max']:.1f} | "
            f"{r['cpu50']:.1f} / {r['cpu95']:.1f} | {r['fuel']:.1f} kg | "
            f"{r['speed']:.3f} m/s | {r['miss']:.3f} m |"
        )
    print()
    return {"flights_p95_s": pct(walls_all["default"], 95)}


# --------------------------------------------------------------------------------------------
# codegen: a generated custom solver (opt-in; needs qocogen, which the project does not install)
# --------------------------------------------------------------------------------------------


def section_codegen(repeat: int, nodes=(20,)) -> dict:
    """QOCOGEN's generated C solver (what cvxpygen's QOCOGEN back end builds) beside the QOCO
    library on the same landing SOCP: generation and gcc times, and the solve time each reports
    as the fastest of many runs."""
    import contextlib
    import io
    import re
    import shutil
    import subprocess
    import tempfile

    print("== codegen: QOCOGEN's generated solver beside the QOCO library, same problem data")
    try:
        import qocogen
    except ImportError:
        print("   skipped: qocogen is not installed (the project does not use it; for this")
        print("   comparison only: .venv/bin/pip install qocogen==0.1.9)\n")
        return {}
    gcc = shutil.which("gcc")
    if gcc is None:
        print("   skipped: no gcc\n")
        return {}
    import qoco

    from lander_guidance.ecos_direct import EcosDirect

    problem = problem_for(TABLE2[1][1])
    for n in nodes:
        socp = LandingSocp(n)
        socp.set_parameters(problem, 12.85)
        program = EcosDirect(socp.problem, CANON_BACKEND)
        d = program.fill()
        q = np.asarray(program.dims["q"], dtype=np.int32)
        n_lin = program.dims["l"]
        kkt = d.c.size + d.g.shape[0] + d.a.shape[0]
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            with contextlib.redirect_stdout(io.StringIO()):
                qocogen.generate_solver(
                    d.c.size, d.g.shape[0], d.a.shape[0], None, d.c, d.a, d.b, d.g, d.h, n_lin,
                    int(q.size), q, output_dir=tmp, name="landing",
                )  # fmt: skip
            t_gen = time.perf_counter() - t0
            src = Path(tmp) / "landing"
            files = ["runtest.c", "qoco_custom.c", "cone.c", "kkt.c", "ldl.c", "utils.c"]
            lines = sum(len((src / f).read_text().splitlines()) for f in files)
            t0 = time.perf_counter()
            subprocess.run([gcc, "-O3", "-march=native", "-o", "runtest", *files, "-lm"],
                           cwd=src, check=True, capture_output=True)  # fmt: skip
            t_cc = time.perf_counter() - t0
            out = subprocess.run(["./runtest"], cwd=src, check=True, capture_output=True,
                                 text=True).stdout  # fmt: skip
        custom_ms = float(re.search(r"Solvetime: ([0-9.eE+-]+) ms", out).group(1))
        custom_obj = float(re.search(r"obj: ([0-9.eE+-]+)", out).group(1))
        lib = qoco.QOCO()
        lib.setup(d.c.size, d.g.shape[0], d.a.shape[0], None, d.c, d.a, d.b, d.g, d.h, n_lin,
                  int(q.size), q, verbose=0)  # fmt: skip
        times = []
        for _ in range(200 * repeat):
            t0 = time.perf_counter()
            res = lib.solve()
            times.append(time.perf_counter() - t0)
        lib_ms = 1e3 * min(times)
        print(f"  N = {n} nodes (KKT {kkt} rows): generation {t_gen:.1f} s, {lines} lines of C, "
              f"gcc -O3 {t_cc:.1f} s; fastest solve: generated {custom_ms:.3f} ms, QOCO library "
              f"{lib_ms:.3f} ms ({lib_ms / custom_ms:.2f}x); objectives {custom_obj:.6f} / "
              f"{res.obj:.6f}")  # fmt: skip
    print()
    return {}


SECTIONS = {
    "search": section_search,
    "resolve": section_resolve,
    "rate": section_rate,
    "replan": section_replan,
    "flights": section_flights,
}
#: opt-in sections (not in "all")
EXTRA = {"codegen": section_codegen}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per measurement (scales N)")
    parser.add_argument("--section", choices=[*SECTIONS, *EXTRA, "all"], default="all")
    parser.add_argument("--codegen-nodes", type=int, nargs="+", default=[20],
                        help="node counts of the codegen section")  # fmt: skip
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"Guidance benchmark, Table 2 input sets; load average at start {load:.2f} on "
          f"{os.cpu_count()} cores\n")  # fmt: skip
    warm_up()
    if args.section in EXTRA:
        section_codegen(args.repeat, tuple(args.codegen_nodes))
    names = list(SECTIONS) if args.section == "all" else [args.section]
    for name in names if args.section not in EXTRA else []:
        SECTIONS[name](args.repeat)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average at the end {load:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
