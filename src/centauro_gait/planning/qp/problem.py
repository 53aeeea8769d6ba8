"""The QP of one MPC iteration, and the least-squares form every cost family returns.

A cost family of :mod:`centauro_gait.planning.qp` returns one :class:`LsqTerm`,

    ½ Σ_r w_r (L_r v + ρ_r)²,   ρ = R_v v_ref + R_f vec(feet) + ρ_0,

whose rows ``L`` depend on the parameters and the gait structure only, and whose residual is
affine in the iteration's data (velocity reference (2,) and current footholds (4, 2)). The
reference build (:func:`~centauro_gait.planning.qp.build.build_qp`) adds ``LᵀWL`` to H and
``LᵀWρ`` to g; the cached strategy (:mod:`centauro_gait.planning.solve.cached`) keeps ``LᵀWL``
per structure and the gradient map ``LᵀW [R_v | R_f | ρ_0]`` so that g = G [v_ref; feet; 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .layout import Layout

#: Columns of the gradient map: v_ref (2), vec(feet) (8), constant (1).
N_DATA = 11


@dataclass(frozen=True)
class LsqTerm:
    """One cost family: ½ Σ_r w_r (L_r v + ρ_r)² with ρ = R_v v_ref + R_f vec(feet) + ρ_0.

    Attributes:
        name: Family name (the equation it implements).
        L: (r, n) rows acting on the decision vector.
        w: (r,) weights (units of the family's cost per unit residual squared).
        Rv: (r, 2) residual per unit of the velocity reference (s), or None.
        Rf: (r, 8) residual per unit of the current footholds (row-major (4, 2)), or None.
        r0: (r,) constant residual (m or m/s), or None.
    """

    name: str
    L: np.ndarray
    w: np.ndarray
    Rv: np.ndarray | None = None
    Rf: np.ndarray | None = None
    r0: np.ndarray | None = None

    @cached_property
    def WL(self) -> np.ndarray:
        """(r, n) W L (computed once)."""
        return self.L * self.w[:, None]

    def hessian(self) -> np.ndarray:
        """(n, n) LᵀWL."""
        return self.L.T @ self.WL

    def residual(self, v_ref: np.ndarray, feet: np.ndarray) -> np.ndarray:
        """(r,) ρ for this iteration's data."""
        rho = np.zeros(self.L.shape[0])
        if self.Rv is not None:
            rho += self.Rv @ v_ref
        if self.Rf is not None:
            rho += self.Rf @ np.reshape(feet, 8)
        if self.r0 is not None:
            rho += self.r0
        return rho

    def gradient(self, v_ref: np.ndarray, feet: np.ndarray) -> np.ndarray:
        """(n,) LᵀWρ."""
        return self.WL.T @ self.residual(v_ref, feet)

    def gradient_map(self) -> np.ndarray:
        """(n, 11) G with LᵀWρ = G [v_ref; vec(feet); 1]."""
        R = np.zeros((self.L.shape[0], N_DATA))
        if self.Rv is not None:
            R[:, 0:2] = self.Rv
        if self.Rf is not None:
            R[:, 2:10] = self.Rf
        if self.r0 is not None:
            R[:, 10] = self.r0
        return self.WL.T @ R


def lsq_term(name: str, L, w, Rv=None, Rf=None, r0=None) -> LsqTerm:
    """An :class:`LsqTerm` from maps of any leading shape (flattened to rows)."""
    L = np.asarray(L, dtype=float)
    n = L.shape[-1]
    L = L.reshape(-1, n)
    r = L.shape[0]
    w = np.broadcast_to(np.asarray(w, dtype=float).reshape(-1) if np.ndim(w) else w, (r,))

    def rows(a, k):
        return None if a is None else np.asarray(a, dtype=float).reshape(r, *k)

    return LsqTerm(name, L, np.array(w, dtype=float), rows(Rv, (2,)), rows(Rf, (8,)), rows(r0, ()))


@dataclass
class QP:
    """A built MPC QP: min ½vᵀHv + gᵀv s.t. l ≤ Cv ≤ u, Av = b.

    Attributes:
        families: row slices of C per constraint family ("zmp_A", "zmp_B", "zmp_point",
            "footspan").
        one_sided: families whose rows are one-sided (counted once in ``n_inequalities``).
    """

    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    A: np.ndarray
    b: np.ndarray
    layout: Layout
    families: dict[str, slice]
    one_sided: tuple[str, ...] = ()

    @property
    def n_variables(self) -> int:
        return self.H.shape[0]

    @property
    def n_inequalities(self) -> int:
        """Structural number of one-sided inequality rows (two per two-sided row)."""
        one = sum(self.families[f].stop - self.families[f].start for f in self.one_sided)
        return 2 * self.C.shape[0] - one

    @property
    def n_active_inequalities(self) -> int:
        """One-sided rows with a finite bound at this phase."""
        return int(np.isfinite(self.l).sum() + np.isfinite(self.u).sum())

    @property
    def n_equalities(self) -> int:
        return self.A.shape[0]

    def violations(self, v: np.ndarray) -> dict[str, float]:
        """Largest violation of each constraint family at ``v`` (0 when satisfied)."""
        Cv = self.C @ v
        out = {}
        for name, sl in self.families.items():
            lo = np.where(np.isfinite(self.l[sl]), self.l[sl] - Cv[sl], 0.0)
            hi = np.where(np.isfinite(self.u[sl]), Cv[sl] - self.u[sl], 0.0)
            out[name] = float(max(0.0, lo.max(initial=0.0), hi.max(initial=0.0)))
        out["consistency"] = float(np.abs(self.A @ v - self.b).max(initial=0.0))
        return out

    def objective(self, v: np.ndarray) -> float:
        return float(0.5 * v @ self.H @ v + self.g @ v)
