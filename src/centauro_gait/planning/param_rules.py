"""The validation rules of :class:`~centauro_gait.planning.params.Params`, in one table.

A field's kind (number, integer, pair, flag, or its ``Literal`` mode's values) comes from its
annotation (:data:`KINDS`), its range from :data:`RULES`, the conditions between fields from the
small checks of :data:`CROSS_CHECKS`; :meth:`Params.validate` runs the three passes in that
order, so every message names the first invalid field and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, Literal, get_args, get_origin, get_type_hints

import numpy as np

from ..exceptions import ParameterError
from ..legs import FOOTSPAN_PAIRS
from .params import Params


def _kind(hint: Any) -> tuple[str, tuple[str, ...]]:
    """(kind, allowed values of a mode) of a field from its annotation (see :func:`check_kind`)."""
    if get_origin(hint) is Literal:
        return "mode", get_args(hint)
    kinds = {bool: "flag", int: "integer", float: "number", tuple[float, float]: "pair"}
    if hint in kinds:
        return kinds[hint], ()
    if hint == float | None:
        return "optional", ()
    raise TypeError(f"no validation kind for the annotation {hint!r}")  # a new field's type


def check_kind(name: str, kind: str, allowed: tuple[str, ...], value: Any) -> None:
    """Raise :class:`ParameterError` unless ``value`` is of its field's kind: ``mode``: one of
    ``allowed`` (its ``Literal``'s values); ``flag``: a bool; ``number``, ``integer`` (integral:
    ``RULES``), ``optional`` (or None), ``pair`` (tuple of two floats): finite numbers."""
    if kind == "mode":
        if not isinstance(value, str) or value not in allowed:
            raise ParameterError(f"{name} must be one of {list(allowed)}, got {value!r}")
        return
    if kind == "flag":
        if not isinstance(value, bool):
            raise ParameterError(f"{name} must be true or false, got {value!r}")
        return
    if kind == "optional" and value is None:
        return
    if kind != "pair" and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not np.all(np.isfinite(np.asarray(value, dtype=float))):
        raise ParameterError(f"{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class _Rule:
    """Range of one field: ``ok(value)`` holds, else "<name> must be <allowed>, got <value>"."""

    name: str
    ok: Callable[[Any], bool]
    allowed: str


_POSITIVE = (
    "dt",
    "T",
    "h",
    "g",
    "mass",
    "stance_length",
    "stance_width",
    "T_min",
    "wz_max",
    "wz_acc_max",
    "swing_height",
)
_NON_NEGATIVE = tuple(
    "w_acc w_footstep w_jerk w_zmp_aux w_aux_jerk w_foot_reg w_terminal v_min_step w_slack"
    " w_slack_l1 swing_leg_moment swing_leg_mass".split()
)

#: The range of every field that has one (kinds are checked before, so values are finite).
RULES: tuple[_Rule, ...] = (
    _Rule("gait_commit_slots", lambda v: isinstance(v, int) and v >= 0, "an integer >= 0"),
    *(_Rule(n, lambda v: isinstance(v, int) and v >= 1, "an integer >= 1") for n in ("M", "M_P")),
    *(_Rule(n, lambda v: v > 0, "> 0") for n in _POSITIVE),
    _Rule("delta_p", lambda v: min(v) > 0, "> 0 on both axes"),
    _Rule("beta", lambda v: 0.75 <= v < 1.0, "in [0.75, 1) (duty cycle: three legs stand)"),
    _Rule("alpha", lambda v: 0.0 < v < 1.0, "in the open interval (0, 1)"),
    _Rule("designation_inset", lambda v: v is None or 0 <= v <= 0.5, "in [0, 0.5] (None: derived)"),
    _Rule("adaptive_ratio", lambda v: v >= 1.0, ">= 1"),
    *(_Rule(n, lambda v: v >= 0, ">= 0") for n in _NON_NEGATIVE),
    _Rule("w_vel", lambda v: min(v) >= 0, ">= 0 on both axes"),
    _Rule("v_max", lambda v: min(v) > 0, "> 0 on both axes"),
)


def _check_zmp_margin(p: Params) -> None:
    bound = 0.5 * min(p.stance_length, p.stance_width)
    if not 0.0 <= p.zmp_margin < bound:
        raise ParameterError(
            f"zmp_margin must be in [0, {bound}) m (half the nominal stance), got {p.zmp_margin!r}"
        )


def _check_adaptive_alpha(p: Params) -> None:
    if p.partition == "adaptive" and p.alpha != 0.5:
        raise ParameterError(
            f"partition='adaptive' needs alpha = 0.5 (the nominal stance depends on the "
            f"partition when alpha != 0.5), got alpha={p.alpha!r}"
        )


def _check_zmp_model(p: Params) -> None:
    """The swing-leg shift moves the bounds of the polygon rows (12): support="report" has none."""
    if p.zmp_model != "cart_table" and p.support == "report":
        raise ParameterError(
            f"zmp_model={p.zmp_model!r} shifts the point-polygon rows, which support='report' "
            "does not have: use support 'hybrid' or 'point', or zmp_model 'cart_table'"
        )


def _check_regularisation(p: Params) -> None:
    if p.w_jerk <= 0 and p.w_aux_jerk <= 0:
        raise ParameterError("w_jerk or w_aux_jerk must be > 0 (the QP Hessian is singular)")


def _check_timing(p: Params) -> None:
    """Horizon M·Δt ≥ T/4, Δt ≤ T/4 and swing (1-β)T ≥ Δt."""
    if p.horizon < p.slot_time - 1e-12:
        raise ParameterError(
            f"the horizon M*dt = {p.horizon:.3g} s is too short for the gait: it must be "
            f">= T/4 = {p.slot_time:.3g} s so that every landing is planned before lift-off"
        )
    if p.dt > p.slot_time:
        raise ParameterError(f"dt must be <= T/4 = {p.slot_time}, got {p.dt!r}")
    if p.swing_time < p.dt:
        raise ParameterError(
            f"beta={p.beta} and T={p.T} give a swing of {p.swing_time:.3g} s, shorter "
            f"than dt={p.dt}; need (1-beta)*T >= dt"
        )


def _check_predicted_footholds(p: Params) -> None:
    """A leg swings at most once every two slots (see gait.py), so the horizon must not hold
    more touchdowns of one leg than there are predicted footholds."""
    max_touchdowns = math.floor(p.horizon / (2 * p.slot_time)) + 1
    if max_touchdowns > p.M_P:
        raise ParameterError(
            f"M_P must be >= {max_touchdowns} for a horizon of M*dt = {p.horizon:.3g} s "
            f"and stride T = {p.T} s, got M_P={p.M_P}"
        )


def _check_footspan(p: Params) -> None:
    """Footspan bounds ordered (min <= max), and the nominal stance inside them (26)."""
    for pair, (lo, hi) in (
        ("footspan_lr", (p.footspan_lr_min, p.footspan_lr_max)),
        ("footspan_fb", (p.footspan_fb_min, p.footspan_fb_max)),
    ):
        if any(a > b for a, b in zip(lo, hi, strict=True)):
            raise ParameterError(f"{pair}_min must be <= {pair}_max, got {lo} and {hi}")
    nominal = p.nominal_offsets
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = p.footspan_bounds(idx)
        d = nominal[i] - nominal[j]
        if np.any(d < lo - 1e-12) or np.any(d > hi + 1e-12):
            name = "footspan_lr" if idx < 2 else "footspan_fb"
            raise ParameterError(
                f"{name}_min/{name}_max = {lo.tolist()}/{hi.tolist()} exclude the nominal stance "
                f"(stance_length={p.stance_length}, stance_width={p.stance_width} gives "
                f"p_{i + 1} - p_{j + 1} = {np.round(d, 4).tolist()})"
            )


#: Field name → (kind, allowed values of a mode), in field order, from the annotations of Params.
_HINTS = get_type_hints(Params)
KINDS: dict[str, tuple[str, tuple[str, ...]]] = {
    f.name: _kind(_HINTS[f.name]) for f in fields(Params)
}

#: Conditions between fields, checked in this order once every field is in its range.
CROSS_CHECKS: tuple[Callable[[Params], None], ...] = (
    _check_zmp_margin,
    _check_adaptive_alpha,
    _check_zmp_model,
    _check_regularisation,
    _check_timing,
    _check_predicted_footholds,
    _check_footspan,
)
