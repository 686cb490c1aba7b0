"""Time the controller per tick: reference lookup, PD, IK estimator, allocation, and the whole tick.

An episode is flown first with the controller in closed loop on the simple rigid-body plant of the
controller tests, along a straight rest-to-rest path from (40, 80, 100) to (-40, -10, -1.18) in
14 s (cubic time law, 15 nodes/s) plus a 4 s hold. Its states are then replayed through a fresh
controller, timing each stage, and p50 / p99 are reported in microseconds for every combination
of reference mode and allocation method. The target for the SLSQP path is p99 < 2 ms per tick.

With ``--scenario table2-2`` (any scenario name) the path is instead planned by the project's
guidance for that scenario's start and target: a fuel-optimal path, whose opening arc asks for a
thrust direction the upright vehicle cannot produce, so the out-of-reach ticks are timed too.

The allocation section (``--section allocation``) replays the wrench demands of a real episode:
one offline episode (``lander_bringup.offline``: guidance, the paper's controller and the pybullet
plant) of ``--alloc-scenario`` is flown per profile, its states are replayed through a fresh
controller to collect the body wrench it asked for at every tick, and the same list is fed to
every allocator, interleaved tick by tick so that machine load falls on all of them alike:

- ``slsqp``: the paper's path (``LanderController.allocate``: SLSQP warm-started from the previous
  tick, the bounded least-squares fallback), then the plant's clip;
- ``miqp``: the fuel-aware mixed-integer QP as the controller runs it, through the same call: the
  kept per-pattern bounds (``lander_control.miqp_certificate``) leave a few pattern QPs to solve,
  DAQP's branch and bound only when one of them does not finish;
- ``miqp/bnb``: the same MIQP by DAQP's branch and bound on every tick (the bounds switched off),
  and ``miqp/bnb+inc`` with the previous tick's on/off pattern as an incumbent bound;
- ``bb/<library>``: the same MIQP by a best-first branch and bound in Python whose node QPs are
  solved by daqp, quadprog, proxqp, osqp, highs or clarabel (``bench/alloc_solvers.py``).

Reported per allocator: allocation time p50 / p99 / max, |Q| (eq. 31) after the on/off rule,
propellant per tick, failures, pattern QPs or branch-and-bound nodes, and the cost gap to ``miqp``'s
optimum. Then the fuel-weight trade-off of ``miqp`` on the same wrenches. The targets, on each
profile: ``miqp`` p99 at most 50 us and at least 10x below ``slsqp``'s, with |Q| no worse than
SLSQP's after its clip (the exit status is 1 when one is missed).

    PYTHONPATH=src python bench/bench_control.py --rate-hz 60
    PYTHONPATH=src python bench/bench_control.py --scenario table2-2
    PYTHONPATH=src python bench/bench_control.py --section allocation --alloc-scenario table2-2
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "control"))

import alloc_solvers  # noqa: E402
from control_plant import PlantState, RigidBodyPlant, line_path, run_closed_loop  # noqa: E402

from lander_control import (  # noqa: E402
    ControllerConfig,
    LanderController,
    pd,  # noqa: E402
)
from lander_control.controller import ATTITUDE_REFERENCE  # noqa: E402
from lander_control.miqp_allocation import MiqpAllocator  # noqa: E402
from lander_core import rotations  # noqa: E402
from lander_core.profile import load_profile  # noqa: E402

START_M = np.array([40.0, 80.0, 100.0])
TARGET_M = np.array([-40.0, -10.0, -1.18])
T_F_S = 14.0
HOLD_S = 4.0
STAGES = ("reference", "pd", "ik", "allocation", "clip_residual", "compute")
ZERO3 = np.zeros(3)


def planned_path(profile, scenario: str):
    """The guidance's path for a scenario, flown by this profile."""
    from lander_core import files
    from lander_guidance import plan
    from lander_guidance.problem import problem_from_dict

    data = dict(files.load_yaml(files.resolve(scenario, "scenarios")), profile=profile.name)
    result = plan(problem_from_dict(data, name=scenario))
    if result.path is None:
        raise SystemExit(f"guidance found no path for {scenario}: {result.reason}")
    print(
        f"guidance: {scenario}, t_f {result.t_f_s:.2f} s, planned propellant "
        f"{result.fuel_kg:.1f} kg"
    )
    return result.path


def fly_episode(profile, path, rate_hz: float) -> list:
    ctrl = LanderController(profile, ControllerConfig.from_mapping({"rate_hz": rate_hz}), path)
    plant = RigidBodyPlant(
        profile,
        PlantState(
            path.pos_world_m[0].copy(),
            path.vel_world_m_s[0].copy(),
            rotations.IDENTITY.copy(),
            np.zeros(3),
            profile.wet_mass_kg,
        ),
    )
    log = run_closed_loop(ctrl, plant, path.t_f_s + HOLD_S, rate_hz)
    miss = np.linalg.norm(log["pos"][-1] - path.pos_world_m[-1])
    print(
        f"episode: {len(log['states'])} ticks at {rate_hz:g} Hz, final miss {miss * 100:.2f} cm, "
        f"propellant used {log['mass'][0] - log['mass'][-1]:.1f} kg"
    )
    return log["states"]


def time_stages(profile, path, states, params: dict) -> dict[str, np.ndarray]:
    """Replay the states through the controller's stages, in the order ``compute`` runs them."""
    cfg = ControllerConfig.from_mapping(params)
    ctrl = LanderController(profile, cfg, path)
    ref_lookup = ctrl.reference.lookup
    estimator, allocator, clip = ctrl.estimator, ctrl.allocator, ctrl.clip
    out = {k: np.empty(len(states)) for k in STAGES}
    clock = time.perf_counter
    for i, s in enumerate(states):
        t0 = clock()
        ref = ref_lookup(s.pos_world_m, s.t_s)
        t1 = clock()
        accel = pd.position_acceleration(
            ref.pos_world_m,
            ref.vel_world_m_s,
            ref.accel_world_m_s2,
            s.pos_world_m,
            s.vel_world_m_s,
            cfg.kp_position,
            cfg.kd_position,
        )
        q_ddot = pd.attitude_q_ddot(
            s.q_world_body,
            s.omega_world_rad_s,
            ATTITUDE_REFERENCE,
            ZERO3,
            ZERO3,
            cfg.kp_attitude,
            cfg.kd_attitude,
        )
        t2 = clock()
        wrench = estimator.wrench(s.q_world_body, s.omega_world_rad_s, s.mass_kg, accel, q_ddot)
        target = wrench.vector
        t3 = clock()
        _, thrust, _ = ctrl.allocate(target)  # SLSQP, with the failure policy
        t4 = clock()
        allocator.residual_n(clip.apply(thrust), target)
        t5 = clock()
        out["reference"][i], out["pd"][i], out["ik"][i] = t1 - t0, t2 - t1, t3 - t2
        out["allocation"][i], out["clip_residual"][i] = t4 - t3, t5 - t4
    # the facade as the node calls it, on the same states
    ctrl.reset(path)
    for i, s in enumerate(states):
        t0 = clock()
        ctrl.compute(s, s.t_s)
        out["compute"][i] = clock() - t0
    out["_failed"] = np.array([ctrl.stats.failed_solves + ctrl.stats.unreachable])
    out["_iterations"] = np.array(
        [ctrl.stats.iterations_total / max(ctrl.stats.solves, 1), ctrl.stats.iterations_max]
    )
    return out


def tick_section(args) -> bool:
    profile = load_profile(args.profile)
    if args.scenario is None:
        path = line_path(profile, START_M, TARGET_M, T_F_S)
    else:
        path = planned_path(profile, args.scenario)
    states = fly_episode(profile, path, args.rate_hz)
    print(
        f"profile {profile.name}; per-tick cost in microseconds, p50 / p99 over "
        f"{len(states)} states x {args.repeat} replays"
    )
    header = f"{'reference':>9} {'allocation':>11} " + " ".join(f"{k:>15}" for k in STAGES)
    print(header + f" {'fallbk':>6} {'iter mean/max':>14}")
    worst_p99 = 0.0
    for mode in ("kdtree", "time"):
        for method in ("slsqp", "slsqp_fuel", "miqp"):
            params = {"reference_mode": mode, "allocation_method": method}
            runs = [time_stages(profile, path, states, params) for _ in range(args.repeat)]
            pooled = {k: np.concatenate([r[k] for r in runs]) * 1e6 for k in STAGES}
            cells = []
            for k in STAGES:
                p50, p99 = np.percentile(pooled[k], [50, 99])
                cells.append(f"{p50:7.1f}/{p99:7.1f}")
            p99_compute = float(np.percentile(pooled["compute"], 99))
            if method == "slsqp":
                worst_p99 = max(worst_p99, p99_compute)
            it_mean, it_max = runs[0]["_iterations"]
            print(
                f"{mode:>9} {method:>11} "
                + " ".join(f"{c:>15}" for c in cells)
                + f" {int(runs[0]['_failed'][0]):>6} {it_mean:7.2f}/{int(it_max):<6}"
            )
    budget_us = 1e6 / 120.0
    print(
        f"SLSQP path: worst whole-tick p99 {worst_p99:.0f} us (target < 2000 us; a 120 Hz tick "
        f"is {budget_us:.0f} us)"
    )
    return worst_p99 < 2000.0


# -- allocation on the wrench demands of a real episode -----------------------------------------
def episode_wrenches(profile, scenario: str) -> tuple[list[np.ndarray], float]:
    """Fly one offline episode with the paper's controller; the wrench it asked for per tick."""
    from lander_bringup.offline import fly
    from lander_core.scenario import load_scenario

    cfg = ControllerConfig()
    episode = fly(load_scenario(scenario), profile, control=cfg, keep_states=True)
    r = episode.result
    print(
        f"episode: {scenario}, profile {profile.name}, allocation slsqp: "
        f"{'landed' if r is not None and r.landed else 'not landed'}, {len(episode.states)} "
        f"ticks, propellant {r.propellant_used_kg:.1f} kg of {episode.guidance.fuel_kg:.1f} planned"
    )
    # replaying the states in order gives the same demands (the controller is deterministic and
    # the wrench depends on the state and the reference only, not on the allocation)
    ctrl = LanderController(profile, cfg, episode.guidance.path)
    wrenches = []
    for s in episode.states:
        cut = ctrl.stats.cutoff_ticks
        ctrl.compute(s, s.t_s)
        if ctrl.stats.cutoff_ticks == cut and ctrl.last_detail is not None:
            wrenches.append(ctrl.last_detail.wrench.vector.copy())
    dt_s = float(np.median(np.diff([s.t_s for s in episode.states])))
    return wrenches, dt_s


class _ControllerPath:
    """An allocation method through ``LanderController.allocate`` (failure policy included)."""

    def __init__(self, name, profile, params, incumbent=False, pattern_bounds=True):
        self.name = name
        self.ctrl = LanderController(profile, ControllerConfig.from_mapping(params))
        if incumbent or not pattern_bounds:
            th = profile.thrusters
            self.ctrl.allocator = MiqpAllocator(
                self.ctrl.matrix,
                th.clip,
                profile.body.torque_norm_m,
                self.ctrl.config,
                incumbent=incumbent,
                pattern_bounds=pattern_bounds,
            )
        self.nodes = 0

    def solve(self, wrench):
        result, thrust, _ = self.ctrl.allocate(wrench)
        # branch-and-bound nodes, or the pattern QPs the kept bounds left (one of them is 0)
        self.nodes = getattr(result, "nodes", 0) + getattr(result, "qp_solves", 0)
        return thrust, self.nodes

    @property
    def failures(self) -> int:
        return self.ctrl.stats.failed_solves


def allocation_section(args) -> bool:
    ok = True
    for profile_name in args.alloc_profiles.split(","):
        profile = load_profile(profile_name)
        wrenches, dt_s = episode_wrenches(profile, args.alloc_scenario)
        clip = profile.thrusters.clip
        params = {"allocation_method": "miqp"}
        weights = dict(item.split("=") for item in args.fuel_weights.split(",") if item)
        if profile.name in weights:
            params["miqp_fuel_weight"] = float(weights[profile.name])
        paths = [
            _ControllerPath("slsqp", profile, {}),
            _ControllerPath("miqp", profile, params),
            _ControllerPath("miqp/bnb", profile, params, pattern_bounds=False),
            _ControllerPath("miqp/bnb+inc", profile, params, incumbent=True, pattern_bounds=False),
        ]
        n_controller = len(paths)
        ref_alloc = paths[1].ctrl.allocator
        missing = []
        searches = args.alloc_searches.split(",") if args.alloc_searches else []
        for node_cls in alloc_solvers.NODE_SOLVERS:
            if node_cls.name not in searches:
                continue
            try:
                bb = alloc_solvers.PythonBranchAndBound(ref_alloc, node_cls)
            except ImportError:
                missing.append(node_cls.name)
                continue
            bb.name = f"bb/{node_cls.name}"
            bb.failures = 0
            paths.append(bb)
        n = len(wrenches)
        times = {p.name: np.full((args.alloc_repeat, n), np.nan) for p in paths}
        thrusts = {p.name: np.empty((n, 8)) for p in paths}
        nodes = {p.name: np.zeros(n) for p in paths}
        failed = {p.name: 0 for p in paths}
        clock = time.perf_counter
        for rep in range(args.alloc_repeat):
            # the controller paths every replay; the Python searches (slow) once
            active = paths if rep == 0 else paths[:n_controller]
            for p in active:
                if isinstance(p, _ControllerPath):
                    p.ctrl.reset(None)  # stats, warm start and the previous on/off pattern
            for k, w in enumerate(wrenches):
                order = active if (k + rep) % 2 == 0 else active[::-1]
                for p in order:
                    t0 = clock()
                    thrust, nn = p.solve(w)
                    times[p.name][rep, k] = clock() - t0
                    if rep == 0:
                        if thrust is None:
                            failed[p.name] += 1
                            thrust = np.zeros(8)
                        thrusts[p.name][k] = thrust
                        nodes[p.name][k] = nn
        for p in paths:
            if isinstance(p, _ControllerPath):
                failed[p.name] = p.failures  # of the last replay (each replays the same list)
            else:  # the Python searches: node QPs their library did not solve
                failed[p.name] += p.node_failures
        alpha = profile.propellant.alpha_kg_per_n_s
        residual = {}
        cost = {}
        for p in paths:
            applied = np.array([clip.apply(t) for t in thrusts[p.name]])
            residual[p.name] = np.array(
                [ref_alloc.residual_n(t, w) for t, w in zip(applied, wrenches, strict=True)]
            )
            cost[p.name] = np.array(
                [ref_alloc.objective(t, w) for t, w in zip(applied, wrenches, strict=True)]
            )
            thrusts[p.name] = applied
        print(
            f"profile {profile.name}: {n} wrench demands; slsqp, miqp, miqp/bnb, miqp/bnb+inc: "
            f"{args.alloc_repeat} interleaved replays, bb/*: one; miqp fuel weight "
            f"{ref_alloc.fuel_weight:g}"
        )
        print(
            "  times in us: 'all' pools every call, 'min' takes each tick's fastest replay (what "
            "the allocation costs without preemption); |Q| in N after the plant's on/off rule; "
            f"propellant in g per {dt_s * 1e3:.2f} ms tick; fail: solver failures (bb/*: node QPs "
            "not solved, plus ticks without an answer); QPs/nodes: miqp's pattern QPs left by the "
            "kept bounds, the others' branch-and-bound nodes; cost gap: J - J(miqp), 1e-9 is about "
            "the J of 1 N of residual, '>1e-9' counts ticks"
        )
        if missing:
            print(f"  not installed: {', '.join(missing)}")
        print(
            f"  {'allocator':>13} {'all p50':>8} {'p99':>8} {'min p50':>8} {'p99':>8} "
            f"{'p99/slsqp':>9}  {'|Q| mean':>9} {'p50':>8} {'p99':>8}  {'prop/tick':>9} "
            f"{'fail':>4} {'QPs/nodes m/max':>15} {'gap max':>8} {'>1e-9':>5}"
        )
        base = cost["miqp"]
        best_of = {k: np.nanmin(v, axis=0) * 1e6 for k, v in times.items()}
        p99_slsqp = float(np.percentile(best_of["slsqp"], 99))
        stats = {}
        for p in paths:
            t = times[p.name].ravel() * 1e6
            t = t[np.isfinite(t)]
            q = residual[p.name]
            p50, p99 = np.percentile(t, [50, 99])
            b50, b99 = np.percentile(best_of[p.name], [50, 99])
            prop_g = alpha * dt_s * thrusts[p.name].sum(axis=1) * 1e3
            gap = cost[p.name] - base
            stats[p.name] = (b50, b99, q)
            gap_cells = (
                f"{gap.max():8.1e} {int(np.sum(gap > 1e-9)):>5}"
                if p.name != "slsqp"
                else f"{'':>8} {'':>5}"
            )
            print(
                f"  {p.name:>13} {p50:8.1f} {p99:8.1f} {b50:8.1f} {b99:8.1f} "
                f"{b99 / p99_slsqp:9.3f}  {q.mean():9.1f} {np.median(q):8.2f} "
                f"{np.percentile(q, 99):8.1f}  {prop_g.mean():9.2f} {failed[p.name]:>4} "
                f"{nodes[p.name].mean():8.1f}/{int(nodes[p.name].max()):<6} " + gap_cells
            )
        q_s, q_m = residual["slsqp"], residual["miqp"]
        diff = q_m - q_s
        print(
            f"  miqp against slsqp, tick by tick: |Q| worse by more than 1 N on "
            f"{int(np.sum(diff > 1.0))} of {n} ticks (at most {diff.max():.1f} N), better by more "
            f"than 1 N on {int(np.sum(diff < -1.0))} (at most {-diff.min():.1f} N); propellant "
            f"{thrusts['miqp'].sum() / thrusts['slsqp'].sum():.3f} x slsqp's"
        )
        _, p99_m, _ = stats["miqp"]
        met = p99_m <= 50.0 and p99_m * 10.0 <= p99_slsqp and q_m.mean() <= q_s.mean()
        print(
            f"  targets (on 'min' times): miqp p99 {p99_m:.1f} us (<= 50), slsqp p99 / miqp p99 "
            f"{p99_slsqp / p99_m:.1f} (>= 10), |Q| mean {q_m.mean():.1f} vs slsqp "
            f"{q_s.mean():.1f} N: {'met' if met else 'missed'}"
        )
        ok = ok and met
        tradeoff(profile, wrenches, dt_s, ref_alloc, args)
    return ok


def tradeoff(profile, wrenches, dt_s, ref_alloc, args) -> None:
    """|Q| and propellant per tick of miqp against its fuel weight, on the same wrenches."""
    th = profile.thrusters
    alpha = profile.propellant.alpha_kg_per_n_s
    print(f"  fuel-weight trade-off, profile {profile.name} (open loop on the same demands):")
    print(
        f"  {'weight c':>9} {'|Q| mean':>9} {'p50':>8} {'p99':>8}  {'prop/tick g':>11} {'QPs':>6}"
    )
    for c in (1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1):
        cfg = ControllerConfig.from_mapping({"allocation_method": "miqp", "miqp_fuel_weight": c})
        alloc = MiqpAllocator(ref_alloc.matrix, th.clip, profile.body.torque_norm_m, cfg)
        q, prop, nn = [], [], []
        for w in wrenches:
            r = alloc.solve(w)
            t = r.thrust_n if r.success else np.zeros(8)
            q.append(alloc.residual_n(t, w))
            prop.append(alpha * dt_s * t.sum() * 1e3)
            nn.append(r.qp_solves + r.nodes)
        q = np.array(q)
        print(
            f"  {c:9.0e} {q.mean():9.1f} {np.median(q):8.2f} {np.percentile(q, 99):8.1f}  "
            f"{np.mean(prop):11.2f} {np.mean(nn):6.1f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="gfoldlander", help="vehicle profile name or path")
    ap.add_argument("--rate-hz", type=float, default=60.0, help="control rate of the episode")
    ap.add_argument("--repeat", type=int, default=3, help="replays per combination (pooled)")
    ap.add_argument("--scenario", default=None, help="fly the guidance's path for this scenario")
    ap.add_argument(
        "--section", choices=("ticks", "allocation", "all"), default="all", help="what to run"
    )
    ap.add_argument(
        "--alloc-scenario", default="table2-2", help="the episode whose wrench demands are replayed"
    )
    ap.add_argument(
        "--alloc-profiles", default="gfoldlander,paper", help="profiles of the allocation section"
    )
    ap.add_argument("--alloc-repeat", type=int, default=3, help="replays of the wrench list")
    ap.add_argument(
        "--alloc-searches",
        default=",".join(n.name for n in alloc_solvers.NODE_SOLVERS),
        help="node-QP libraries of the Python branch and bound, comma-separated ('' for none: "
        "the slow ones take minutes on paper)",
    )
    ap.add_argument(
        "--fuel-weights",
        default="paper=0.01",
        help="miqp fuel weight per profile, PROFILE=C,... (others: the config's; README explains "
        "why paper needs a larger one)",
    )
    args = ap.parse_args(argv)
    ok = True
    if args.section in ("ticks", "all"):
        ok = tick_section(args) and ok
    if args.section in ("allocation", "all"):
        ok = allocation_section(args) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
