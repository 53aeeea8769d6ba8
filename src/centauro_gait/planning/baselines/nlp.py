"""Receding-horizon planner on the exact non-convex problem of :mod:`.nlp_problem` (eq. 12).

The baseline that optimises the footholds inside the bilinear polygon constraint directly
with a local NLP solver (SLSQP or trust-constr), warm-started from the previous solution.
"""

from __future__ import annotations

import time

import numpy as np

from ...exceptions import InfeasibleQPError, ParameterError, QPDiagnostics
from ..params import Params
from ..phase import build_phase
from ..plan import Plan
from .global_problem import BaselinePlanner, build_global_problem, plan_from_global
from .nlp_problem import (
    METHODS,
    SUPPORTS,
    NLPProblem,
    NLPResult,
    random_guess,
    shifted_guess,
)


class NLPPlanner(BaselinePlanner):
    """Receding-horizon planner on the exact non-convex problem (module docstring).

    Args:
        params: Planner parameters (same weights and gait as the joint QP; ``zmp_model`` must be
            ``"cart_table"``: the bilinear rows have no swing-leg shift).
        method: ``"SLSQP"`` (default) or ``"trust-constr"``.
        support: ``"point"`` (eq. 12, default) or ``"square"`` (δp-square hull).
        random_init: None: warm start from the previous solution shifted by one knot
            (footholds matched by touchdown time; the heuristic of :mod:`.global_problem` for new
            ones and at the first iteration); an int seed: every iteration starts from
            :func:`random_guess` (for the local-minima study).
        options: Extra options of ``scipy.optimize.minimize``.
        com: Initial planar CoM position (m), as for ``WalkingMPC``.
        feet: (4, 2) initial footholds (m), as for ``WalkingMPC``.
    """

    name = "nlp"

    def __init__(
        self,
        params: Params | None = None,
        method: str = "SLSQP",
        support: str = "point",
        random_init: int | None = None,
        options: dict | None = None,
        com: np.ndarray | tuple[float, float] = (0.0, 0.0),
        feet: np.ndarray | None = None,
    ):
        super().__init__(params, com, feet)
        if method not in METHODS:
            raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
        if support not in SUPPORTS:
            raise ParameterError(f"support must be one of {SUPPORTS}, got {support!r}")
        if self.params.zmp_model != "cart_table":
            raise ParameterError(
                f"zmp_model={self.params.zmp_model!r}: the NLP baseline has only the cart-table "
                "ZMP of eq. (3) in its bilinear rows; use zmp_model 'cart_table'"
            )
        self.method, self.support, self.options = method, support, options
        self.solver = f"scipy-{method}"
        self.rng = None if random_init is None else np.random.default_rng(random_init)
        self.last_nlp: NLPProblem | None = None
        self.last_result: NLPResult | None = None

    def warm_start(self, nlp: NLPProblem) -> np.ndarray:
        """Previous solution shifted by one knot (:func:`shifted_guess`)."""
        res = self.last_result
        return shifted_guess(self.last_nlp, None if res is None else res.w, nlp)

    def step(
        self,
        x: np.ndarray,
        v_ref: np.ndarray,
        *,
        t: float | None = None,
        contacts: np.ndarray | None = None,
        footholds: np.ndarray | None = None,
    ) -> Plan:
        """Plan from measured state ``x`` (6,) and velocity reference ``v_ref`` (2,); the measured
        time ``t``, ``contacts`` and ``footholds`` as for
        :meth:`~centauro_gait.planning.mpc.WalkingMPC.step` (:mod:`..realtime`).

        Raises:
            InfeasibleQPError: the NLP solver did not converge or its solution violates a
                constraint by more than :data:`NLP_VIOLATION_TOL` (diagnostics attached).
        """
        x, v, t_start = self._prepare(x, v_ref, t, contacts, footholds)
        phase = build_phase(self.gait, self.t, v)
        problem = build_global_problem(self.params, phase, x, v, self.feet, self.maps)
        nlp = NLPProblem(problem, self.support)
        w0 = random_guess(nlp, self.rng) if self.rng is not None else self.warm_start(nlp)
        setup = time.perf_counter() - t_start
        self.qp_size = (nlp.n, nlp.n_rows + nlp.fs_A.shape[0], 0)
        res = nlp.solve(w0, self.method, self.options)
        if not res.ok:
            diag = QPDiagnostics(
                self.solver,
                f"{res.status} (success={res.success})",
                self.k,
                res.solve_time,
                nlp.n,
                nlp.n_rows + nlp.fs_A.shape[0],
                0,
                {
                    k: v
                    for k, v in (("zmp", res.zmp_violation), ("footspan", res.footspan_violation))
                    if v > 0
                },
            )
            raise InfeasibleQPError("NLP not solved", diag)
        self.last_nlp, self.last_result = nlp, res
        plan = plan_from_global(
            problem,
            nlp.global_w(res.w),
            solver=self.solver,
            status=res.status,
            iterations=res.iterations,
            setup_time=setup,
            solve_time=res.solve_time,
            objective=res.cost,
        )
        return self._finish(plan)
