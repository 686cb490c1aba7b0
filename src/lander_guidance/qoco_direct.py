"""QOCO on the problem data cvxpy compiled once, with the solver's setup kept between solves.

QOCO (Chari and Açıkmeşe 2025, arXiv:2503.12658) is a primal-dual interior-point method for
second-order cone programs in the same standard form as ECOS, so it reads the data of
:class:`~lander_guidance.ecos_direct.ConeProgram`. Unlike ECOS, its Python interface keeps the
workspace of a setup (the KKT structure, its fill-reducing ordering and symbolic factorisation)
and accepts new numbers for the same sparsity pattern (``update_vector_data``,
``update_matrix_data``). A re-solve of a landing SOCP with new parameter values therefore costs
one parameter-to-data product and the interior-point iterations, nothing else.

Limits that shape how it is used (measured on the landing SOCP, see ``bench/bench_guidance.py``):

* QOCO has no infeasibility certificate: on an infeasible problem it runs to its iteration
  limit and reports ``QOCO_MAX_ITER`` or ``QOCO_NUMERICAL_ERROR``. A feasible landing SOCP
  converges in 12 to 20 iterations, so the limit is kept low (``SolverSettings.qoco_max_iters``)
  and a failed attempt is handed to the next solver of the list (ECOS), which certifies
  infeasibility.
* An attempt that does not solve leaves state in the workspace that moves the next answer in
  its last digits; the workspace is then set up afresh (a setup measured 0.3-0.6 ms at
  33-73 nodes), so that an answer does not depend on the solves before it.
* Iterative refinement of the KKT solves hits its own limit on every step here without
  changing the result; it is off by default (``SolverSettings.qoco_max_ir_iters``).
* The objective is linear (no P), so the KKT matrix's first block is only QOCO's static
  regularisation (``SolverSettings.qoco_static_reg``; QOCO's default 1e-13). On the improved
  GNC's re-plans (5 nodes/s, thrust cone and lateral jerk bound) a landing probe took up to 73
  iterations at 1e-13 and at most 27 at :data:`STATIC_REG_P` (1e-9), the median unchanged (16),
  the propellant the same as ECOS's to 3e-6 relative (``bench/bench_guidance.py``, section
  replan); on the paper's release problems at 15 nodes/s the same setting makes QOCO fail the
  check on 1 to 4 of 18 probes that land (ECOS then answers), so the re-plan's solver orders
  set it and the release planner's does not. Every answer is checked on the problem data
  (:meth:`QocoDirect.check`).
"""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np

from lander_guidance.ecos_direct import ConeData, ConeProgram

#: the static regularisation of the KKT matrix's first block the re-plan's solver orders set
#: (QOCO's own default: 1e-13)
STATIC_REG_P = 1e-9

#: QOCO's status strings (qoco.interface)
QOCO_SOLVED = "QOCO_SOLVED"
QOCO_SOLVED_INACCURATE = "QOCO_SOLVED_INACCURATE"
#: how an attempt that found no feasible point is reported (the beginning of its status): it ran
#: to the iteration limit, or stopped with a point whose primal residual (equality or cone,
#: relative, as :meth:`QocoDirect.check` measures it) exceeds :data:`NO_POINT_RESIDUAL`. That
#: is what QOCO does on an infeasible problem, having no certificate (on the improved GNC's
#: re-plans: residuals of 4e-4 to 5e-2). Any other failure (a feasible point with a duality gap
#: or dual residual too large, a numerical error) says nothing about feasibility.
NO_FEASIBLE_POINT = "QOCO found no feasible point"
NO_POINT_RESIDUAL = 1e-4


def qoco_available() -> bool:
    """True when the qoco package can be imported."""
    try:
        import qoco  # noqa: F401
    except ImportError:
        return False
    return True


class QocoDirect(ConeProgram):
    """One QOCO workspace for one compiled problem: set up at the first solve, updated after."""

    def __init__(self, problem: cp.Problem, canon_backend: str) -> None:
        super().__init__(problem, canon_backend)
        if self.dims["e"]:
            raise ValueError("QOCO has no exponential cone")
        self._solver = None
        self._opts: dict[str, object] = {}
        self.n_setups = 0

    def forget(self) -> None:
        """Drop the workspace: the next solve sets up anew. QOCO scales the data of its setup
        and keeps that scaling for later data, so an answer depends, at its tolerance, on what
        the workspace was set up with; a flight that must not depend on the flights before it
        starts from a fresh one."""
        self._solver, self._opts = None, {}

    def solve(self, opts: dict[str, object]):
        """(data, QOCO's result) for the current Parameter values (setup reused after the
        first solve)."""
        import qoco

        d = self.fill()
        if self._solver is None:
            solver = qoco.QOCO()
            q = np.asarray(self.dims["q"], dtype=np.int32)
            solver.setup(
                d.c.size, d.g.shape[0], d.a.shape[0], None, d.c, d.a, d.b, d.g, d.h,
                self.dims["l"], int(q.size), q, verbose=0, **opts,
            )  # fmt: skip
            self._solver, self._opts = solver, dict(opts)
            self.n_setups += 1
        else:
            if opts != self._opts:
                self._solver.update_settings(**opts)
                self._opts = dict(opts)
            self._solver.update_vector_data(c=d.c, b=d.b, h=d.h)
            self._solver.update_matrix_data(A=d.a.data, G=d.g.data)
        return d, self._solver.solve()

    def run(
        self, opts: dict[str, object], accept_inaccurate: float
    ) -> tuple[str, float, str, dict[int, np.ndarray] | None]:
        """One QOCO attempt: (cvxpy-style status, solver time, note, values by variable id).

        The solver time counts QOCO's setup only in the solve that ran it. The values are given
        only when the status is optimal.
        """
        first = self._solver is None
        try:
            d, res = self.solve(opts)
        except ImportError:
            return "solver unavailable (qoco not installed)", 0.0, "", None
        except (ValueError, ArithmeticError, TypeError, RuntimeError) as exc:
            self._solver = None  # start from a fresh setup next time
            return f"solver error ({type(exc).__name__}: {exc})", 0.0, "", None
        t_solver = float(res.solve_time_sec) + (float(res.setup_time_sec) if first else 0.0)
        status, note = qoco_status(res, accept_inaccurate)
        residuals = self.residuals(d, res)
        if status == cp.OPTIMAL:
            broken = ", ".join(
                f"{key} {value:.1e}" for key, value in residuals.items()
                if not value <= accept_inaccurate
            )  # fmt: skip
            if broken:
                status = f"QOCO {res.status} failed the solution check ({broken})"
        if status != cp.OPTIMAL:
            primal = max(residuals["primal equality"], residuals["primal cone"])
            at_limit = int(res.iters) >= int(opts.get("max_iters", math.inf))
            if at_limit or not primal <= NO_POINT_RESIDUAL:
                status = (
                    f"{NO_FEASIBLE_POINT} ({res.iters} iterations, primal residual "
                    f"{primal:.1e}): {status}"
                )
        values = self.values(np.asarray(res.x)) if status == cp.OPTIMAL else None
        if values is None:
            # an attempt that did not solve leaves state in QOCO's workspace that moves the next
            # answer in its last digits (measured 1e-8 m): set up afresh, so that a solve does
            # not depend on what was solved before it
            self._solver = None
        return status, t_solver, note if values is not None else "", values

    def residuals(self, d: ConeData, res) -> dict[str, float]:
        """The returned point's residuals, recomputed on the problem data (see :meth:`check`);
        all infinite when the point is not finite."""
        x, y, z = np.asarray(res.x), np.asarray(res.y), np.asarray(res.z)
        keys = ("primal equality", "primal cone", "dual residual", "dual cone", "gap")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            return dict.fromkeys(keys, math.inf)
        slack = d.h - d.g @ x
        scale_b = 1.0 + max(_inf_norm(d.b), _inf_norm(d.h))
        scale_c = 1.0 + _inf_norm(d.c)
        return {
            "primal equality": _inf_norm(d.a @ x - d.b) / scale_b,
            "primal cone": _cone_violation(slack, self.dims) / scale_b,
            "dual residual": _inf_norm(d.a.T @ y + d.g.T @ z + d.c) / scale_c,
            "dual cone": _cone_violation(z, self.dims) / scale_c,
            "gap": abs(float(d.c @ x + d.b @ y + d.h @ z)) / (1.0 + abs(float(d.c @ x))),
        }

    def check(self, d: ConeData, res, tol: float) -> str:
        """What is wrong with a returned point, measured on the problem data itself; empty
        when nothing is.

        QOCO's own residuals are not enough: at its iteration limit it has been seen to report
        QOCO_SOLVED_INACCURATE with a primal residual of 4e-10 for a point whose true residual
        was 0.4. Primal and dual residuals, cone membership of the slack h - G x and of the dual
        z, and the duality gap are therefore recomputed here, each relative to the size of the
        data it involves.
        """
        worst = self.residuals(d, res)
        if not all(math.isfinite(v) for v in worst.values()):
            return "not finite"
        bad = [f"{key} {value:.1e}" for key, value in worst.items() if not value <= tol]
        return ", ".join(bad)


def _inf_norm(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0


def _cone_violation(v: np.ndarray, dims: dict) -> float:
    """How far ``v`` lies outside the nonnegative orthant times the second-order cones."""
    n_lin = dims["l"]
    worst = max(0.0, -float(np.min(v[:n_lin]))) if n_lin else 0.0
    sizes = np.asarray(dims["q"], dtype=np.int64)
    if sizes.size:
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        cones = v[n_lin:]
        heads = cones[starts]
        tails_sq = np.add.reduceat(cones * cones, starts) - heads * heads
        worst = max(worst, float(np.max(np.sqrt(np.maximum(tails_sq, 0.0)) - heads)))
    return worst


def qoco_status(res, accept_inaccurate: float) -> tuple[str, str]:
    """The cvxpy-style status of a QOCO result, and a note when an inaccurate one is taken."""
    if res.status == QOCO_SOLVED:
        return cp.OPTIMAL, ""
    if res.status == QOCO_SOLVED_INACCURATE:
        pres, dres, gap = float(res.pres), float(res.dres), float(res.gap)
        relgap = gap / abs(res.obj) if res.obj else math.inf
        lim = accept_inaccurate
        if max(pres, dres) <= lim and min(gap, relgap) <= lim:
            return cp.OPTIMAL, f"QOCO inaccurate accepted (pres {pres:.1e}, gap {gap:.1e})"
        return cp.OPTIMAL_INACCURATE, ""
    return f"QOCO {res.status.removeprefix('QOCO_').lower()} after {res.iters} iterations", ""
