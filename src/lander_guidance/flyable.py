"""A plan the vehicle can fly: the problem the SOCP solves, and the terminal vertical descent.

A :class:`~lander_core.problem.GuidanceProblem` may ask for two things besides the paper's
Problem 2 (both off by default; :mod:`lander_core.problem` describes them):

* a thrust margin: the SOCP's thrust bounds become the problem's plan bounds
  (:meth:`~lander_core.problem.GuidanceProblem.plan_thrust_bounds_n`) instead of the rated ones;
* a terminal descent: the SOCP plans to a gate ``h`` above the target (along ``-g``), arriving at
  ``v`` straight down, and :func:`append_descent` adds the last ``h / v`` seconds: constant
  velocity, thrust acceleration ``u = -g`` (exactly the hover thrust), mass
  ``m(t) = m_gate exp(-alpha |g| t)`` (the guidance's burn model ``m_dot = -alpha |F|`` with
  ``|F| = m |g|``), node spacing as close to the problem's node rate as a whole number of
  intervals allows. The SOCP's reserve is raised by the descent's burn (its lambda lowered), so
  the whole plan keeps eq. 19; a fixed time of flight is the whole plan's, the descent included.

:func:`socp_problem` gives the problem the SOCP solves; :func:`append_descent` the whole path.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from lander_core.problem import GuidanceProblem, ProblemError
from lander_core.types import GuidancePath


def up_direction(problem: GuidanceProblem) -> np.ndarray:
    """``-g / |g|`` (+Z without gravity): the direction of the terminal descent's gate."""
    g = np.asarray(problem.gravity_m_s2, dtype=float)
    norm = float(np.linalg.norm(g))
    return -g / norm if norm > 0.0 else np.array([0.0, 0.0, 1.0])


def descent_burn_factor(problem: GuidanceProblem) -> float:
    """``m_end / m_gate = exp(-alpha |g| h / v)`` of the terminal descent (1 without one)."""
    descent = problem.terminal_descent
    if descent is None:
        return 1.0
    g = float(np.linalg.norm(problem.gravity_m_s2))
    return math.exp(-problem.vehicle.alpha_kg_per_n_s * g * descent.duration_s)


def socp_problem(problem: GuidanceProblem) -> GuidanceProblem:
    """The problem the SOCP solves for ``problem`` (a checked one): the plan's thrust bounds and,
    with a terminal descent, the gate as its target. Unchanged when neither is asked for.

    Raises :class:`~lander_core.problem.ProblemError` naming the field when the descent leaves
    no propellant reserve or no time of flight.
    """
    out = problem
    if problem.constraints.thrust_margin is not None:
        lo, hi = problem.plan_thrust_bounds_n()
        out = replace(
            out,
            vehicle=replace(problem.vehicle, thrust_min_n=lo, thrust_max_n=hi),
            constraints=replace(out.constraints, thrust_margin=None),
        )
    descent = problem.terminal_descent
    if descent is None:
        return out
    up = up_direction(problem)
    veh = problem.vehicle
    reserve_at_gate = problem.reserve_mass_kg / descent_burn_factor(problem)
    # necessary: hover thrust within the plan's bounds at the heaviest touchdown and the lightest
    # gate the propellant allows
    why = descent_thrust_problem(problem, veh.wet_mass_kg, when="touchdown") or (
        descent_thrust_problem(problem, reserve_at_gate, when="gate")
    )
    if why:
        raise ProblemError(why)
    lam = 1.0 - (reserve_at_gate - veh.dry_mass_kg) / veh.propellant_kg
    if lam <= 0.0:
        raise ProblemError(
            f"terminal_descent: the descent burns {reserve_at_gate - problem.reserve_mass_kg:.1f}"
            " kg, more than the propellant the problem allows"
        )
    t_f = problem.time_of_flight_s
    if t_f is not None:
        t_f -= descent.duration_s
        if t_f <= 0.0:
            raise ProblemError(
                f"time_of_flight_s: {problem.time_of_flight_s:g} s leaves no time before the "
                f"terminal descent ({descent.duration_s:g} s)"
            )
    return replace(
        out,
        target_pos_m=problem.target_pos_m + descent.gate_height_m * up,
        target_vel_m_s=-descent.speed_m_s * up,
        target_accel_m_s2=np.zeros(3),
        constraints=replace(out.constraints, max_propellant_fraction=lam),
        time_of_flight_s=t_f,
        terminal_descent=None,
    )


def descent_thrust_problem(problem: GuidanceProblem, gate_mass_kg: float, *, when: str = "") -> str:
    """Why the vehicle cannot hover down the descent within the plan's thrust bounds from a gate
    mass of ``gate_mass_kg`` ("" when it can); ``when`` checks only the "gate" or "touchdown"."""
    if problem.terminal_descent is None:
        return ""
    g = float(np.linalg.norm(problem.gravity_m_s2))
    lo, hi = problem.plan_thrust_bounds_n()
    start_n = gate_mass_kg * g
    end_n = start_n * descent_burn_factor(problem)
    if when != "touchdown" and start_n > hi:
        return (
            f"terminal_descent: the hover thrust at the gate, {start_n:.0f} N, exceeds the plan's "
            f"largest thrust {hi:.0f} N"
        )
    if when != "gate" and end_n < lo:
        return (
            f"terminal_descent: the hover thrust at touchdown, {end_n:.0f} N, is below the plan's "
            f"smallest thrust {lo:.0f} N"
        )
    return ""


def append_descent(gate_path: GuidancePath, problem: GuidanceProblem) -> GuidancePath:
    """``gate_path`` (the SOCP's, ending at the gate) followed by the terminal descent of
    ``problem``; the fuel and the message cover the whole plan."""
    descent = problem.terminal_descent
    if descent is None:
        return gate_path
    up = up_direction(problem)
    g = np.asarray(problem.gravity_m_s2, dtype=float)
    g_norm = float(np.linalg.norm(g))
    duration = descent.duration_s
    rate = problem.discretisation.nodes_per_second
    n = max(int(math.ceil(duration * rate - 1e-9)), 1)  # intervals of the descent
    tau = np.linspace(0.0, duration, n + 1)[1:]  # time since the gate, the gate excluded
    gate_pos = np.asarray(gate_path.pos_world_m[-1], dtype=float)
    gate_mass = float(gate_path.mass_kg[-1])
    alpha = problem.vehicle.alpha_kg_per_n_s
    pos = gate_pos - (descent.speed_m_s * tau)[:, None] * up
    pos[-1] = gate_pos - descent.gate_height_m * up  # exactly at the touchdown point's height
    vel = np.tile(-descent.speed_m_s * up, (n, 1))
    accel = np.tile(-g, (n, 1))
    mass = gate_mass * np.exp(-alpha * g_norm * tau)
    t0 = float(gate_path.t_s[-1])
    fuel = float(gate_path.mass_kg[0] - mass[-1])
    return replace(
        gate_path,
        t_s=np.concatenate([gate_path.t_s, t0 + tau]),
        pos_world_m=np.vstack([gate_path.pos_world_m, pos]),
        vel_world_m_s=np.vstack([gate_path.vel_world_m_s, vel]),
        accel_thrust_m_s2=np.vstack([gate_path.accel_thrust_m_s2, accel]),
        mass_kg=np.concatenate([gate_path.mass_kg, mass]),
        sigma_m_s2=np.concatenate([gate_path.sigma_m_s2, np.full(n, g_norm)]),
        fuel_kg=fuel,
        message=(
            f"{gate_path.message}; then straight down at {descent.speed_m_s:g} m/s from "
            f"{descent.gate_height_m:g} m above the target ({duration:.2f} s)"
        ),
    )
