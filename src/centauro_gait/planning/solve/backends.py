"""Solver layer: any qpsolvers backend by name, with status, iterations and time.

The default is ``"daqp"`` (its own API, two-sided rows). ``"proxsuite"`` calls ProxQP's dense
solver directly with the QP's two-sided rows l ≤ C v ≤ u. Every other name is a qpsolvers
backend (``"proxqp"`` is ProxQP through qpsolvers), which receives the rows split into
one-sided G v ≤ h.
Splitting a narrow two-sided row into two opposite half-planes makes ProxQP's
infeasibility detection fire on feasible problems at tight tolerances, hence the
native path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import qpsolvers

from ...exceptions import InfeasibleQPError, ParameterError, QPDiagnostics
from ..qp.problem import QP

DEFAULT_SOLVER = "daqp"

#: Largest constraint violation (m) accepted from a backend that reports success.
VIOLATION_TOL = 1e-4

NATIVE = "proxsuite"

#: Settings of the native ProxQP path.
#: ProxQP's default infeasibility thresholds (1e-4) declare feasible MPC QPs infeasible; at
#: 1e-9 it still did on 4 of 80 QPs of a 12 s walk (and stopped the closed loop at 3.4 s),
#: at 1e-12 on none (tests/test_qp.py::test_proxsuite_closed_loop).
PROXSUITE_SETTINGS = {
    "eps_abs": 1e-9,
    "eps_rel": 0.0,
    "max_iter": 10000,
    "eps_primal_inf": 1e-12,
    "eps_dual_inf": 1e-12,
}

#: The objective is scaled by this factor before ProxQP sees it (same minimiser). With the
#: Table 1 weights the Hessian reaches ~5e4 and ProxQP's infeasibility test then fires on
#: feasible problems; scaled to ~50 it does not (see tests/test_solver.py).
PROXSUITE_COST_SCALE = 1e-3

#: Tight but robust settings per backend (the global solution is compared to 1e-3..1e-6).
SETTINGS: dict[str, dict] = {
    "proxqp": {"eps_abs": 1e-8, "eps_rel": 0.0, "backend": "dense"},
    "osqp": {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 200000, "verbose": False},
    "daqp": {},
    "quadprog": {},
    "clarabel": {"tol_feas": 1e-9, "tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9},
    "piqp": {},
    "highs": {},
}


def _osqp_settings() -> None:
    try:
        import osqp

        major = int(str(getattr(osqp, "__version__", "0")).split(".")[0])
    except (ImportError, ValueError):
        return
    SETTINGS["osqp"]["polishing" if major >= 1 else "polish"] = True


_osqp_settings()


def available_solvers() -> list[str]:
    """Installed qpsolvers backends (with the ``proxsuite`` alias when proxqp is there)."""
    names = list(qpsolvers.available_solvers)
    if "proxqp" in names:
        names.insert(0, "proxsuite")
    return names


def resolve_solver(name: str) -> str:
    """``name`` if it is the native ProxQP path or an installed qpsolvers backend."""
    if name == NATIVE and "proxqp" in qpsolvers.available_solvers:
        return name
    if name == "daqp" and _has_daqp():
        return name
    if not isinstance(name, str) or name not in qpsolvers.available_solvers:
        raise ParameterError(f"solver must be one of {available_solvers()}, got {name!r}")
    return name


@dataclass
class SolverResult:
    """Outcome of one QP solve."""

    x: np.ndarray
    solver: str
    status: str
    solve_time: float
    iterations: int | None = None


def to_problem(qp: QP) -> qpsolvers.Problem:
    """qpsolvers Problem with one-sided rows G v ≤ h (infinite rows dropped)."""
    fin_u = np.isfinite(qp.u)
    fin_l = np.isfinite(qp.l)
    G = np.vstack([qp.C[fin_u], -qp.C[fin_l]])
    h = np.concatenate([qp.u[fin_u], -qp.l[fin_l]])
    if qp.A.shape[0] == 0:  # some backends (daqp) mishandle empty equality blocks
        return qpsolvers.Problem(qp.H, qp.g, G, h)
    return qpsolvers.Problem(qp.H, qp.g, G, h, qp.A, qp.b)


def solve(
    qp: QP,
    solver: str = DEFAULT_SOLVER,
    initvals: np.ndarray | None = None,
    iteration: int | None = None,
    **settings,
) -> SolverResult:
    """Solve ``qp`` with a qpsolvers backend; raise InfeasibleQPError on failure."""
    real = resolve_solver(solver)
    t0 = time.perf_counter()
    try:
        if real == NATIVE:
            found, x, status, iters = _solve_proxsuite(qp, initvals, settings)
        elif real == "daqp":
            found, x, status, iters = _solve_daqp(qp, settings)
        else:
            opts = dict(SETTINGS.get(real, {}))
            opts.update(settings)
            sol = qpsolvers.solve_problem(to_problem(qp), solver=real, initvals=initvals, **opts)
            found, x = sol.found, sol.x
            status, iters = _status(real, sol), _iterations(real, sol.extras)
    except Exception as exc:  # a backend crash is a failed solve, with diagnostics
        diag = QPDiagnostics(
            real,
            f"exception: {exc}",
            iteration,
            time.perf_counter() - t0,
            qp.n_variables,
            qp.n_inequalities,
            qp.n_equalities,
        )
        raise InfeasibleQPError("QP solver raised", diag) from exc
    elapsed = time.perf_counter() - t0
    ok = bool(found) and x is not None and np.all(np.isfinite(x))
    if ok:
        viol = qp.violations(x)
        ok = max(viol.values()) <= VIOLATION_TOL
    if not ok:
        viol = qp.violations(x) if x is not None and np.all(np.isfinite(x)) else {}
        diag = QPDiagnostics(
            real,
            status,
            iteration,
            elapsed,
            qp.n_variables,
            qp.n_inequalities,
            qp.n_equalities,
            {k: v for k, v in viol.items() if v > 0},
        )
        raise InfeasibleQPError("MPC QP infeasible or not solved", diag)
    return SolverResult(
        x=np.asarray(x), solver=real, status=status, solve_time=elapsed, iterations=iters
    )


def _solve_proxsuite(qp: QP, initvals, settings: dict):
    """ProxQP dense on the two-sided rows (rows with no finite bound dropped)."""
    import proxsuite

    keep = np.isfinite(qp.l) | np.isfinite(qp.u)
    C = qp.C[keep]
    lo = np.where(np.isfinite(qp.l[keep]), qp.l[keep], -1e20)
    hi = np.where(np.isfinite(qp.u[keep]), qp.u[keep], 1e20)
    solver = proxsuite.proxqp.dense.QP(qp.n_variables, qp.n_equalities, C.shape[0])
    opts = {**PROXSUITE_SETTINGS, **settings}
    for key, val in opts.items():
        setattr(solver.settings, key, val)
    solver.settings.verbose = False
    if initvals is not None:
        solver.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
    sc = PROXSUITE_COST_SCALE
    solver.init(qp.H * sc, qp.g * sc, qp.A, qp.b, C, lo, hi)
    if initvals is not None:
        solver.solve(np.asarray(initvals, dtype=float), None, None)
    else:
        solver.solve()
    info = solver.results.info
    found = info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return found, np.array(solver.results.x), str(info.status), int(info.iter)


def _has_daqp() -> bool:
    try:
        import daqp  # noqa: F401
    except ImportError:
        return False
    return True


#: daqp exit flags >= 1 report a solution (1: optimal; others: optimal within the soft or
#: sub-optimality settings); the violation check of :func:`solve` is the final guard.


def _solve_daqp(qp: QP, settings: dict):
    """daqp (dual active set) on the two-sided rows; equalities as immutable active rows."""
    from ctypes import c_int

    import daqp

    keep = np.isfinite(qp.l) | np.isfinite(qp.u)
    big = 1e30
    A = np.vstack([qp.C[keep], qp.A])
    bu = np.concatenate([np.where(np.isfinite(qp.u[keep]), qp.u[keep], big), qp.b])
    bl = np.concatenate([np.where(np.isfinite(qp.l[keep]), qp.l[keep], -big), qp.b])
    sense = np.zeros(A.shape[0], dtype=c_int)
    sense[int(keep.sum()) :] = 5  # ACTIVE | IMMUTABLE: equality
    x, _, exitflag, info = daqp.solve(
        np.ascontiguousarray(qp.H),
        np.ascontiguousarray(qp.g),
        np.ascontiguousarray(A),
        np.ascontiguousarray(bu),
        np.ascontiguousarray(bl),
        sense,
        **settings,
    )
    iters = info.get("iterations") if isinstance(info, dict) else None
    return exitflag >= 1, np.asarray(x), f"daqp exitflag {exitflag}", iters


def _iterations(name: str, extras: dict) -> int | None:
    info = extras.get("info") if extras else None
    for attr in ("iter", "iter_ext", "niter"):
        if info is not None and hasattr(info, attr):
            try:
                return int(getattr(info, attr))
            except (TypeError, ValueError):
                pass
    return None


def _status(name: str, sol: qpsolvers.Solution) -> str:
    info = sol.extras.get("info") if sol.extras else None
    if info is not None and hasattr(info, "status"):
        return str(info.status)
    return "found" if sol.found else "not found"
