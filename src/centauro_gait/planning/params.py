"""Planner parameters: Table 1 of D2.6 plus the choices the report leaves open.

Every field is validated in :meth:`Params.validate` (called on construction): an invalid one
raises :class:`~centauro_gait.exceptions.ParameterError` naming the field and what is allowed.
A field's kind (number, integer, pair, flag, or its ``Literal`` mode's values) comes from its
annotation, its range from the rules table ``param_rules.RULES``, conditions between fields from the
small checks of ``param_rules.CROSS_CHECKS``.
The choices the report does not give (CoM height ``h``, ``w_jerk``, the nominal foot offsets
p̄_j of eq. (24), regularisation, terminal treatment, designation of foot squares) are
documented in ``docs/method.md``.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Literal, get_args

import numpy as np

from ..exceptions import ParameterError
from ..legs import LEG_SIGN_X, LEG_SIGN_Y, PARTITIONS

#: Total mass (kg) of the example-robot-data ``centauro_description`` URDF (arms and head included).
CENTAURO_MASS = 117.118

#: Partition modes: the report's two, and "adaptive" (chosen from the velocity reference,
#: switched only in four-stance phases; see mpc.py and docs/lateral.md).
Partition = Literal["front-back", "left-right", "adaptive"]
#: How the adaptive mode chooses (see ``Params.adaptive_rule``).
AdaptiveRule = Literal["cost", "direction"]
#: Designation rules of the auxiliary supports (see gait.py and docs/method.md).
Designation = Literal["diagonal", "ramp"]
#: Support formulations (see docs/method.md).
Support = Literal["report", "point", "hybrid"]
#: What an infeasible QP does (see ``Params.recovery``).
Recovery = Literal["soft", "off"]
#: How the stride time follows the speed (see ``Params.stride_mode``, planning/envelope.py).
StrideMode = Literal["speed", "fixed"]
#: How the ZMP rows model the robot (``Params.zmp_model``, :mod:`.multibody`).
ZmpModel = Literal["cart_table", "swing_legs"]

#: The allowed values of each mode, derived from the aliases above.
PARTITION_MODES: tuple[str, ...] = get_args(Partition)
ADAPTIVE_RULES: tuple[str, ...] = get_args(AdaptiveRule)
DESIGNATIONS: tuple[str, ...] = get_args(Designation)
SUPPORTS: tuple[str, ...] = get_args(Support)
RECOVERIES: tuple[str, ...] = get_args(Recovery)
STRIDE_MODES: tuple[str, ...] = get_args(StrideMode)
ZMP_MODELS: tuple[str, ...] = get_args(ZmpModel)
#: The partition ``"adaptive"`` starts with.
ADAPTIVE_START: Partition = "front-back"

#: Gravity (m/s²).
GRAVITY = 9.81

#: m_xy, m_z (kg·m, kg) of the swing-leg ZMP shift (``zmp_model="swing_legs"``): least-squares
#: fit of (S) to the angular-momentum part of the whole-body ZMP (Pinocchio's centroidal
#: momentum of the IK's motion) while a leg swings in the closed-loop ``report-margin4`` walk
#: (``python benchmarks/zmp_model_error.py --fit``, docs/data/zmp_model_error.json ``fit``);
#: m_z is close to one leg's mass below the hip yaw, tests/planning/test_zmp_model.py.
SWING_LEG_MOMENT = 5.2
SWING_LEG_MASS = 13.5


def unknown_keys(unknown: set[str] | list[str], allowed: list[str], where: str) -> str:
    """One line: the unknown keys found ``where``, a "did you mean" for each close to an
    allowed one (:func:`difflib.get_close_matches`), and the allowed keys."""
    parts = []
    for key in sorted(unknown, key=str):
        close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
        parts.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return f"unknown key(s) {', '.join(parts)} in {where}; allowed: {sorted(allowed)}"


def _pair(value: Any, name: str) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a pair [x, y] of numbers, got {value!r}") from None
    if arr.shape != (2,):
        raise ParameterError(f"{name} must be a pair [x, y] of numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]))


@dataclass(frozen=True)
class Params:
    """Parameters of the walking pattern generator.

    Table 1 of the report gives the defaults of ``M``, ``M_P``, ``dt``, ``delta_p``,
    the footspan bounds, ``T``, ``beta``, ``w_acc``, ``w_vel`` and ``w_footstep``.
    Pairs are stored as ``(x, y)`` tuples of floats (a list or array is converted). The
    integer fields ``M``, ``M_P`` and ``gait_commit_slots`` refuse non-integers; a whole
    float (``20.0``, as a TOML or JSON file may give) is converted to ``int``. Cost weights
    are unitless factors of their terms (each in the SI units of its quantity squared).

    Attributes:
        M: Control horizon length (knots), eq. (9).
        M_P: Number of predicted footholds per leg (count), eq. (13).
        dt: Discretisation step Δt (s).
        delta_p: Side lengths δp (m) of the equivalent-biped foot squares (Section 3.2).
        footspan_lr_min, footspan_lr_max: Bounds Δp^{1,2} = Δp^{4,3} (m) on p_left - p_right (26).
        footspan_fb_min, footspan_fb_max: Bounds Δp^{2,3} = Δp^{1,4} (m) on p_front - p_rear (26).
        T: Stride time (s) of the crawl gait.
        beta: Duty cycle β (unitless fraction of the stride a leg is on the ground), 0.75 ≤ β < 1.
        w_acc: Weight (unitless) of J_acc (25).
        w_vel: Weights (x, y) (unitless) of J_vel (23).
        w_footstep: Weight (unitless) of J_footstep (24).
        w_jerk: Weight (unitless) of J_jerk (25); not given by the report.
        w_zmp_aux: Weight (unitless) pulling each auxiliary ZMP to the centre of its foot square.
        w_aux_jerk: Regularisation weight (unitless) of the auxiliary jerks u_A, u_B (makes the
            split unique; the joint MPC needs it > 0). ``w_zmp_aux = 0`` or ``w_foot_reg = 0``
            leave the Hessian semidefinite: the MPC then plans on its reference path (with a
            warning).
        w_foot_reg: Regularisation weight (unitless) of every predicted foothold toward one
            stride ahead of the previous foothold (keeps unused foothold variables determined).
        w_terminal: Weight (unitless) of the terminal capturability cost ‖ċ_M + c̈_M/ω - v_ref‖².
        h: CoM height (m) of the cart-table model (4); ω = sqrt(g/h).
        g: Gravity (m/s²).
        alpha: Distribution factor α ∈ (0, 1) (unitless) of eqs. (14)-(15).
        partition: Mode (:data:`Partition`): ``"front-back"`` (I_A = {1,2}), ``"left-right"``
            (I_A = {1,4}) or ``"adaptive"``: chosen while walking by ``adaptive_rule``, switched
            only when all four feet stand at the first two knots.
        adaptive_rule: Mode (:data:`AdaptiveRule`): how ``"adaptive"`` chooses: ``"cost"``
            (default): in every four-stance phase (knots 0 and 1) the MPC plans with both
            partitions and keeps the one whose plan has the lower cost of the global CoM motion
            (:func:`centauro_gait.planning.global_cost.global_cost`: tracking, acceleration, jerk,
            terminal); ``"direction"``: the report's reasoning (Section 3.4), left-right while
            |v_y| > ``adaptive_ratio`` |v_x|, front-back while |v_x| > ``adaptive_ratio`` |v_y|.
        adaptive_ratio: Hysteresis (unitless, ≥ 1) of the adaptive switch: the factor by which
            the other partition must be better (cost rule) or the velocity ratio (direction rule).
        stance_length, stance_width: Nominal stance rectangle (m); p̄_j of (24) are its corners
            relative to the CoM. The default is the centre of the Table 1 footspan bounds.
        v_min_step: Below this reference speed (m/s) no new step is started.
        designation: Mode (:data:`Designation`): which point of its pair each auxiliary ZMP is
            held near where footholds are predicted (``phase.designation_weights``). ``"diagonal"``
            (default): while a leg swings, the pinned system stands on the partner of the
            swinging leg and the other system sits near its leg diagonal to that partner, moved
            toward its other leg by :attr:`inset` (the global point lies inside the stance
            triangle); in four-stance phases the points move linearly. ``"ramp"``: the first
            rule of this library, the free system walks linearly along its pair between the
            pair's own swings.
        designation_inset: λ (unitless) of the diagonal rule, in [0, 0.5]; ``None`` (default):
            derived so that the δp-square around the global point stays ``zmp_margin`` inside
            the stance triangle of the nominal rectangle (:attr:`inset`).
        gait_commit_slots: How many slots (of T/4 each) ahead the swing leg of a slot is fixed.
        footstep_lead: Flag: aim predicted footholds at the CoM expected at mid-stance (see docs).
        footstep_cost_on_fixed: Flag: apply (24) also to feet on fixed footholds (literal).
        support: Mode (:data:`Support`): ``"hybrid"`` (default): at knots where every stance
            foot is known (fixed data) the global ZMP is bounded by the exact point-contact
            polygon (12) of the wheels with ``zmp_margin`` and the auxiliary supports are
            dropped; at knots with predicted footholds the report's decomposition applies.
            ``"point"``: the report's auxiliary supports everywhere plus the point-contact
            polygon where feet are known. ``"report"``: the report's form alone. See
            docs/method.md.
        zmp_margin: Safety margin (m) of the point-contact constraint.
        zmp_model: Mode (:data:`ZmpModel`) of the ZMP the polygon rows (12) bound:
            ``"cart_table"`` (default): the report's z = c - h c̈ / g (3). ``"swing_legs"``: the
            cart-table ZMP plus the shift of the swinging legs' angular momentum, d = [m_xy
            a_xy + m_z (p_xy - c_xy) a_z] / (M g) (a, p the swinging foot's acceleration and
            position on the executed swing profile, c the CoM, M = ``mass``;
            :mod:`centauro_gait.planning.multibody`, eq. (S)): data, the bounds of the rows
            move by -N d. The closed loop in MuJoCo plans with it by default
            (:func:`centauro_gait.physics.closed_loop.closed_loop_planner_params`).
        swing_leg_moment: m_xy (kg·m) of (S): moment of the mass following the swinging foot
            horizontally about the CoM height.
        swing_leg_mass: m_z (kg) of (S): the mass following the swinging foot vertically.
        swing_height: Apex (m) of the swing the robot executes (the bump 64 H s³(1-s)³ of
            :mod:`centauro_gait.wholebody.online`), used by (S) only.
        zmp_between_knots: Flag: also keep the continuous-time ZMP between knots inside the
            polygon (Bézier control points of the cubic ZMP, exact).
        recovery: Mode (:data:`Recovery`): ``"soft"``: an infeasible QP is solved again with
            slack on the support rows and the plan flagged
            (:mod:`centauro_gait.planning.qp.recovery`); ``"off"``: raise.
        w_slack, w_slack_l1: Penalty weights (unitless) of the recovery slacks (m): l2², l1.
        mass: Robot mass (kg), used to turn push forces into accelerations.
        v_max: Box (m/s per axis) the speed envelope is capped by (:meth:`max_speed`); a faster
            reference is scaled back onto the envelope along its direction.
        stride_mode: Mode (:data:`StrideMode`): ``"speed"`` (default): a slot T/4 is shortened by
            whole Δt when the commanded speed needs a shorter stride time to keep the footspan
            bounds (26), down to ``T_min`` (the four-stance phase (β - 3/4)T is kept, the swing
            shortens); the Table 1 T is kept at every speed it reaches. ``"fixed"``: T always.
            See :mod:`centauro_gait.planning.envelope`.
        T_min: Shortest stride time (s) of ``stride_mode="speed"``.
        wz_max: Largest yaw rate (rad/s) of the heading plan (:mod:`.heading`); a faster
            yaw-rate command is followed at this rate.
        wz_acc_max: Largest yaw acceleration (rad/s²) of the heading plan.
    """

    M: int = 20
    M_P: int = 2
    dt: float = 0.05
    delta_p: tuple[float, float] = (0.05, 0.05)
    footspan_lr_min: tuple[float, float] = (-0.3, 0.3)
    footspan_lr_max: tuple[float, float] = (0.3, 0.7)
    footspan_fb_min: tuple[float, float] = (0.6, -0.2)
    footspan_fb_max: tuple[float, float] = (1.2, 0.2)
    T: float = 3.0
    beta: float = 0.8
    w_acc: float = 1.0
    w_vel: tuple[float, float] = (100.0, 1000.0)
    w_footstep: float = 1000.0
    w_jerk: float = 1e-3
    w_zmp_aux: float = 1.0
    w_aux_jerk: float = 1e-3
    w_foot_reg: float = 1.0
    w_terminal: float = 100.0
    h: float = 0.73
    g: float = GRAVITY
    alpha: float = 0.5
    partition: Partition = "front-back"
    adaptive_rule: AdaptiveRule = "cost"
    adaptive_ratio: float = 1.2
    stance_length: float = 0.9
    stance_width: float = 0.5
    v_min_step: float = 0.005
    designation: Designation = "diagonal"
    designation_inset: float | None = None
    gait_commit_slots: int = 1
    footstep_lead: bool = True
    footstep_cost_on_fixed: bool = True
    support: Support = "hybrid"
    zmp_margin: float = 0.01
    zmp_between_knots: bool = True
    zmp_model: ZmpModel = "cart_table"
    swing_leg_moment: float = SWING_LEG_MOMENT
    swing_leg_mass: float = SWING_LEG_MASS
    swing_height: float = 0.1
    recovery: Recovery = "soft"
    w_slack: float = 1e6
    w_slack_l1: float = 1e4
    mass: float = CENTAURO_MASS
    v_max: tuple[float, float] = (0.2, 0.12)
    stride_mode: StrideMode = "speed"
    T_min: float = 1.8
    wz_max: float = 0.3
    wz_acc_max: float = 0.5

    def __post_init__(self) -> None:
        from .param_rules import KINDS

        for name, (kind, _) in KINDS.items():
            value = getattr(self, name)
            if kind == "pair":
                object.__setattr__(self, name, _pair(value, name))
            elif kind == "integer" and isinstance(value, float) and value.is_integer():
                object.__setattr__(self, name, int(value))
        self.validate()

    def __hash__(self) -> int:
        """The hash of the compared fields, computed once: the envelope's and the gait's
        memoised functions take the parameters as a key at every MPC step (issue 20). Not
        pickled (:meth:`__getstate__`): a string's hash differs between processes."""
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash(tuple(getattr(self, f.name) for f in fields(self) if f.compare))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_hash"}

    # ------------------------------------------------------------------ derived
    @property
    def omega(self) -> float:
        """ω = sqrt(g / h) of the cart-table model (4)."""
        return math.sqrt(self.g / self.h)

    @property
    def n_variables(self) -> int:
        """n_V = 4M (auxiliary jerks) + 12 (x̃_0) + 8 M_P (predicted footholds)."""
        return 4 * self.M + 12 + 8 * self.M_P

    @property
    def horizon(self) -> float:
        """Length M·Δt (s) of the prediction horizon."""
        return self.M * self.dt

    @property
    def inset(self) -> float:
        """λ of the ``"diagonal"`` designation (``designation_inset``, or derived).

        While leg s swings, the auxiliary system of its pair stands on the partner q of s and
        the other system's point is (1 - λ) p_diag(q) + λ p_o, with p_o the other leg of that
        pair. The global point α q + (1 - α)((1 - λ) p_diag + λ p_o) (or with α and 1 - α
        exchanged) is a convex combination of the stance triangle's vertices, at the distance
        min(α, 1 - α) λ h from the diagonal edge q-diag, h = LW/√(L² + W²) for the nominal
        L × W rectangle. The derived λ puts the δp-square around it inside the triangle by
        ``zmp_margin``: min(α, 1-α) λ h = ½(δp_x n_x + δp_y n_y) + zmp_margin, with
        n = (W, L)/√(L² + W²) the diagonal's normal (clipped to [0, 0.5]). This is the inset
        of a pair across the walking direction for the lighter system; the pair of each system:
        :meth:`inset_across`; along the walking direction, :attr:`inset_along`.
        """
        if self.designation_inset is not None:
            return float(self.designation_inset)
        return self._derived_inset(square=True)

    def inset_across(self, share: float) -> float:
        """λ of a pair across the walking direction whose system carries ``share`` (unitless:
        α for I_A, 1 - α for I_B) of the global ZMP (14)-(15): share · λ h = ½(δp_x n_x +
        δp_y n_y) + ``zmp_margin`` (:attr:`inset`), so that the global point moved by this
        pair's λ sits exactly the square's margin inside the stance triangle.

        :attr:`inset` solves the same equation with min(α, 1 - α) for both pairs, which puts
        the point moved by the heavier system's pair (1 - α)/α deeper than the square needs
        (1.5 × at α = 0.4): a larger ZMP sway than the triangle asks for, on top of the sway
        the decomposition itself needs for α ≠ ½ (the lateral line α y_A + (1 - α) y_B of the
        global ZMP misses the crossing of the stance diagonals), and the walk ran 11 % slow
        across the pairs at low speed (left-right, 0.2 × the envelope at 247.5°,
        docs/envelope.md). Equal to :attr:`inset` for α = ½ and for a given
        ``designation_inset``.
        """
        if self.designation_inset is not None:
            return float(self.designation_inset)
        return self._derived_inset(square=True, share=share)

    @property
    def inset_along(self) -> float:
        """λ of a pair whose two legs swing in consecutive slots (one side of the walking
        direction: hind, then fore), i.e. a pair along the walking direction.

        The free point moves along its pair, so for such a pair λ sways the designated ZMP along
        the walking direction, ahead while a hind leg swings and behind while a fore leg swings,
        which the lead of (24) (a CoM moving at v_ref) does not model: the walk ran fast at low
        speed (left-right forward at 0.05 m/s: 9.6 % fast at α = 0.5, 17 % at α = 0.4, with
        λ = 0.201 / 0.252; docs/envelope.md). Along the walking direction the derived λ keeps
        only what bounds the executed ZMP inside the triangle by ``zmp_margin``: for
        ``support="hybrid"`` and ``"point"`` (the wheels' polygon shrunk by ``zmp_margin``, (12),
        at every executed knot) the point itself, min(α, 1-α) λ h = zmp_margin; for
        ``"report"`` (the δp-squares are the support) the square, as :attr:`inset`.
        """
        if self.designation_inset is not None:
            return float(self.designation_inset)
        return self._derived_inset(square=self.support == "report")

    def _derived_inset(self, square: bool, share: float | None = None) -> float:
        L, W = self.stance_length, self.stance_width
        diag = math.hypot(L, W)
        need = self.zmp_margin
        if square:
            need += 0.5 * (self.delta_p[0] * W + self.delta_p[1] * L) / diag
        h = L * W / diag
        if share is None:
            share = min(self.alpha, 1.0 - self.alpha)
        return min(need / (share * h), 0.5)

    @property
    def swing_time(self) -> float:
        """Duration (1-β)T (s) of one swing."""
        return (1.0 - self.beta) * self.T

    @property
    def slot_time(self) -> float:
        """T/4 (s): one leg starts swinging every quarter stride."""
        return self.T / 4.0

    @property
    def nominal_offsets(self) -> np.ndarray:
        """p̄_j of (24): (4, 2) nominal foot positions relative to the CoM, report order.

        A stance_length × stance_width rectangle placed so that the CoM sits where the
        decomposition puts the global ZMP when both pairs stand still: at
        α·(centre of pair A) + (1-α)·(centre of pair B) (eq. 21). Along the partition axis
        the pair-A feet are at (1-α)·L and the pair-B feet at -α·L; across it at ±W/2.
        For α = ½ this is the rectangle centred on the CoM.
        """
        L, W, a = self.stance_length, self.stance_width, self.alpha
        if self.partition in ("front-back", "adaptive"):  # A = {FL, FR} in front
            xs = ((1 - a) * L, (1 - a) * L, -a * L, -a * L)
            ys = tuple(sy * W / 2 for sy in LEG_SIGN_Y)
        else:  # "left-right": A = {FL, RL} on the left
            xs = tuple(sx * L / 2 for sx in LEG_SIGN_X)
            ys = ((1 - a) * W, -a * W, -a * W, (1 - a) * W)
        return np.array([xs, ys], dtype=float).T

    @property
    def partition_legs(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """(I_A, I_B) as array indices (for ``"adaptive"``: those it starts with, front-back)."""
        return PARTITIONS[ADAPTIVE_START if self.partition == "adaptive" else self.partition]

    def max_speed(self, direction) -> float:
        """The speed envelope (m/s) along ``direction`` (a non-zero (2,) vector): the fastest
        reference the gait reaches there (:func:`centauro_gait.planning.envelope.max_speed`)."""
        from .envelope import max_speed

        return max_speed(self, direction)

    def footspan_bounds(self, pair_index: int) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (lower, upper) of (26) for FOOTSPAN_PAIRS[pair_index]."""
        if pair_index < 2:
            return np.array(self.footspan_lr_min), np.array(self.footspan_lr_max)
        return np.array(self.footspan_fb_min), np.array(self.footspan_fb_max)

    # --------------------------------------------------------------- validation
    def validate(self) -> None:
        """Raise :class:`ParameterError` naming the first invalid field.

        Three passes, each in field order: the kind of every field (from its annotation:
        finite number, integer, pair, flag, one of its mode's values), its range
        (``param_rules.RULES``), then the conditions between fields (``param_rules.CROSS_CHECKS``).
        """
        from .param_rules import CROSS_CHECKS, KINDS, RULES, check_kind

        for name, (kind, allowed) in KINDS.items():
            check_kind(name, kind, allowed, getattr(self, name))
        for rule in RULES:
            value = getattr(self, rule.name)
            if not rule.ok(value):
                raise ParameterError(f"{rule.name} must be {rule.allowed}, got {value!r}")
        for check in CROSS_CHECKS:
            check(self)

    # ------------------------------------------------------------------ helpers
    def replace(self, **changes: Any) -> Params:
        """A copy with some fields changed (validated)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ParameterError(unknown_keys(unknown, self.field_names(), "the parameters"))
        return replace(self, **changes)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


# ------------------------------------------------------------------ validation rules
