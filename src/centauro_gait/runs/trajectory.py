"""The planner's executed trajectory (``trajectory.npz`` + ``summary.json``) as read by the IK.

One row per executed MPC knot k (spacing Δt): planar CoM state (c_k, ċ_k, c̈_k), the
constant jerk u_k applied over [t_k, t_k + Δt), the external acceleration ``push_acc``
acting over that interval, planar feet (report order) and the stance flags. A leg's
swing is a run of ``False`` stance rows (lift_off ≤ t < touchdown).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..planning.params import Params

#: Keys the IK reads from ``trajectory.npz``.
REQUIRED_KEYS = ("t", "com", "com_vel", "com_acc", "jerk", "feet", "stance")


@dataclass(frozen=True)
class ExecutedTrajectory:
    """Arrays of an executed plan (K knots).

    Attributes:
        t: (K,) knot times (s).
        com, com_vel, com_acc: (K, 2) planar CoM state at the knots.
        jerk: (K, 2) constant CoM jerk over [t_k, t_k + Δt).
        push_acc: (K, 2) external acceleration over the same interval (zeros if absent).
        feet: (K, 4, 2) planar feet, report order (interpolated for a swinging leg).
        stance: (K, 4) bool, True when the leg stands.
        dt: knot spacing Δt (s).
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    jerk: np.ndarray
    push_acc: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    dt: float

    @property
    def n_knots(self) -> int:
        return int(self.t.shape[0])

    @property
    def t_end(self) -> float:
        """End of the last executed interval, t_{K-1} + Δt."""
        return float(self.t[-1] + self.dt)

    def validate(self) -> None:
        """Raise ParameterError naming the first array of wrong shape or with NaN."""
        K = self.n_knots
        if K < 1:
            raise ParameterError("trajectory t must hold at least one knot")
        shapes = {
            "com": (K, 2),
            "com_vel": (K, 2),
            "com_acc": (K, 2),
            "jerk": (K, 2),
            "push_acc": (K, 2),
            "feet": (K, 4, 2),
            "stance": (K, 4),
        }
        for name, shape in shapes.items():
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ParameterError(f"trajectory {name} must have shape {shape}, got {arr.shape}")
            if name != "stance" and not np.all(np.isfinite(arr)):
                raise ParameterError(f"trajectory {name} must be finite (no NaN or inf)")
        if not np.all(np.isfinite(self.t)) or (K > 1 and np.any(np.diff(self.t) <= 0)):
            raise ParameterError("trajectory t must be finite and strictly increasing")
        if not self.dt > 0:
            raise ParameterError(f"dt must be > 0, got {self.dt!r}")


def trajectory_from_arrays(arrays: dict, dt: float) -> ExecutedTrajectory:
    """Build (and validate) an :class:`ExecutedTrajectory` from a mapping of arrays."""
    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise ParameterError(f"trajectory is missing key(s) {missing}; required {REQUIRED_KEYS}")
    com = np.asarray(arrays["com"], dtype=float)
    push = arrays.get("push_acc")
    traj = ExecutedTrajectory(
        t=np.asarray(arrays["t"], dtype=float).reshape(-1),
        com=com,
        com_vel=np.asarray(arrays["com_vel"], dtype=float),
        com_acc=np.asarray(arrays["com_acc"], dtype=float),
        jerk=np.asarray(arrays["jerk"], dtype=float),
        push_acc=np.zeros_like(com) if push is None else np.asarray(push, dtype=float),
        feet=np.asarray(arrays["feet"], dtype=float),
        stance=np.asarray(arrays["stance"]).astype(bool),
        dt=float(dt),
    )
    traj.validate()
    return traj


def params_from_summary(summary: dict) -> Params:
    """:class:`Params` from the ``"params"`` dict of ``summary.json`` (unknown keys ignored)."""
    raw = summary.get("params", {})
    if not isinstance(raw, dict):
        raise ParameterError(f"summary.json 'params' must be a dict, got {type(raw).__name__}")
    known = set(Params.field_names())
    return Params(**{k: v for k, v in raw.items() if k in known})


def load_run(run_dir: Path | str) -> tuple[ExecutedTrajectory, Params]:
    """Read ``run_dir/trajectory.npz`` and ``run_dir/summary.json``."""
    run_dir = Path(run_dir)
    npz, js = run_dir / "trajectory.npz", run_dir / "summary.json"
    for f in (npz, js):
        if not f.is_file():
            raise ParameterError(f"run_dir must contain {f.name}; not found: {f}")
    params = params_from_summary(json.loads(js.read_text()))
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    return trajectory_from_arrays(arrays, params.dt), params


def save_run(run_dir: Path | str, traj: ExecutedTrajectory, params: Params) -> Path:
    """Write ``trajectory.npz`` and ``summary.json`` (the planner's format) into ``run_dir``."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    zmp = traj.com - traj.com_acc / params.omega**2
    np.savez(
        run_dir / "trajectory.npz",
        t=traj.t,
        com=traj.com,
        com_vel=traj.com_vel,
        com_acc=traj.com_acc,
        jerk=traj.jerk,
        push_acc=traj.push_acc,
        zmp=zmp,
        v_ref=traj.com_vel,
        feet=traj.feet,
        stance=traj.stance,
        mpc_time=np.zeros(traj.n_knots),
    )
    (run_dir / "summary.json").write_text(json.dumps({"params": params.to_dict()}, indent=2))
    return run_dir
