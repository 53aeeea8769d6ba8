"""The data of one iteration of the cached solver (:mod:`.cached`): what an iteration hands
DAQP but the state (:class:`Prepared`, made in the step or ahead of it by ``prefetch``) and
what it returns (:class:`CachedResult`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .structure import Structure


@dataclass
class CachedResult:
    """Outcome of one cached iteration (times in s)."""

    x: np.ndarray
    status: str
    iterations: int
    setup_time: float
    solve_time: float
    objective: float
    cache_hit: bool
    warm: bool


@dataclass
class Prepared:
    """Everything an iteration hands DAQP but the state ``x0``: made by
    :meth:`.cached.CachedQPSolver.solve` itself, or ahead of it in idle time by
    :meth:`.cached.CachedQPSolver.prefetch` (then used only if every input is the same: the phase
    object, template, structure key, feet, reference, heading plan, and the warm-start state
    it was made from).

    Attributes:
        st, hit: the structure and whether it was cached; m: rows handed to DAQP.
        sw, zv, q: the reduced gradient without the b part, the data vector [v_ref; feet; 1]
            and the turned residuals (None: straight) of :meth:`.cached.CachedQPSolver._gradient`.
        Mz, Mb, lo, hi, buf: the rows, their bounds and the buffer set holding them.
        sense: DAQP's initial working set (None: cold); dist: distances between the feet.
        inputs: what the data were made from (:meth:`.cached.CachedQPSolver._inputs`).
        ws: the working set of the solve ahead (prefetch's solve at the predicted state) with
            what the step needs to solve on it directly (:class:`WorkingSet`), or None.
        aff: the solution on ``ws`` as an affine function of the state (:class:`AffineSolution`,
            made in idle time with ``ws``), or None (then the step solves on ``ws`` itself).
        cost: (r₀, R_b), the residuals r = r₀ + R_b δb of the global cost of that solution
            (:func:`~centauro_gait.planning.global_cost.cost_map`; ``adaptive_rule="cost"``),
            or None.
    """

    st: Structure
    hit: bool
    m: int
    sw: np.ndarray
    zv: np.ndarray
    q: np.ndarray | None
    Mz: np.ndarray
    Mb: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    buf: int
    sense: np.ndarray | None
    dist: np.ndarray
    geom: tuple
    inputs: tuple
    ws: WorkingSet | None = None
    aff: AffineSolution | None = None
    cost: tuple | None = None


@dataclass
class WorkingSet:
    """A working set W of the least-distance QP min ½‖z‖² s.t. lo ≤ A z ≤ hi and the data of its
    equality-constrained solution, which do not depend on the bounds (made in idle time).

    Attributes:
        rows: (w,) indices of the rows of W; lower: (w,) True where the lower bound is active.
        A: (w, n) their rows, contiguous; chol: (w, w) lower Cholesky factor of A Aᵀ.
    """

    rows: np.ndarray
    lower: np.ndarray
    A: np.ndarray
    chol: np.ndarray


@dataclass
class AffineSolution:
    """The solution on a working set W of a :class:`Prepared` QP as an affine function of the
    state b (6,): its rows and bounds are fixed, and b moves the bounds of the least-distance
    form affinely (C v = M_z (z - w_z) + M_b b, w_z affine in b), so the equality-constrained
    solution on W is affine in b too, here about the predicted state b₀, δb = b - b₀
    (:func:`.working_set.affine_solution`, made in idle time; :func:`.working_set.solve_affine`
    evaluates it in the step).

    Attributes:
        rows: (w,) the rows of W; sign: (w,) +1 where the lower bound is active, -1 at the upper
            (a multiplier of the right sign has sign · λ ≤ 0).
        b0: (6,) the state the maps are expanded about.
        mu0, mu_b: sign · λ_W = mu0 + mu_b δb ((w,), (w, 6)).
        z0, z_b: z = z0 + z_b δb ((n,), (n, 6)), the least-distance variable.
        c0, c_b: C v = c0 + c_b δb ((m,), (m, 6)): every row's value in the QP's own units.
        lo_t, hi_t: (m,) the bounds widened by the accepted violation (the KKT tolerance).
    """

    rows: np.ndarray
    sign: np.ndarray
    b0: np.ndarray
    mu0: np.ndarray
    mu_b: np.ndarray
    z0: np.ndarray
    z_b: np.ndarray
    c0: np.ndarray
    c_b: np.ndarray
    lo_t: np.ndarray
    hi_t: np.ndarray
