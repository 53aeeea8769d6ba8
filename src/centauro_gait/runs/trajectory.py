"""The ``trajectory.npz`` format: the executed walk, one row per MPC knot.

One row per executed MPC knot k (spacing Δt, t_k = k Δt): planar CoM state (c_k, ċ_k, c̈_k),
the constant jerk u_k applied over [t_k, t_k + Δt), the external acceleration ``push_acc``
acting over that interval, planar feet (report order) and the stance flags. A leg's swing is
a run of ``False`` stance rows (lift_off ≤ t < touchdown).

One schema (:data:`SCHEMA`), one dataclass (:class:`ExecutedTrajectory`), one writer
(:func:`write_trajectory`) and one reader (:func:`read_trajectory`). The walk result
:class:`centauro_gait.walk.runner.Trajectory` is an :class:`ExecutedTrajectory` with the
run's metadata; the IK's test crawl (:mod:`centauro_gait.wholebody.scripted_crawl`) is one
without the MPC's own keys (``cmd``, ``v_ref``, ``mpc_time``, ``footholds``, ``recovered``,
``slack``), which are then absent from the file.

``cmd`` (the command as given, before clipping) and ``yaw`` (the planned heading) were added
within format version 1: they are optional, so a version-1 file written before them reads with
``cmd`` / ``yaw`` None.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError, RunFileError
from .storage import Field, check_shapes, read_npz, write_npz

#: Version of the format, stored in the file under ``format_version``.
FORMAT_VERSION = 1

#: File name inside a run directory.
FILE_NAME = "trajectory.npz"

_MPC = "absent when the trajectory was not walked by the MPC (e.g. the IK's test crawl)"

#: key → shape (K knots), unit, meaning. Order of the file.
SCHEMA: dict[str, Field] = {
    "t": Field(("K",), "s", "knot times t_k = k Δt"),
    "com": Field(("K", 2), "m", "planar CoM c_k (world x, y)"),
    "com_vel": Field(("K", 2), "m/s", "CoM velocity ċ_k"),
    "com_acc": Field(("K", 2), "m/s²", "CoM acceleration c̈_k (without the push)"),
    "zmp": Field(("K", 2), "m", "ZMP c_k - c̈_k / ω² of the cart-table model"),
    "zmp_shift": Field(
        ("K", 2),
        "m",
        "ZMP shift d_k of the swinging legs in the plan's model (zmp_model='swing_legs', "
        "planning/multibody.py): the model's ZMP is zmp + zmp_shift; absent for the "
        "cart-table model",
        required=False,
    ),
    "cmd": Field(
        ("K", 3),
        "m/s, m/s, rad/s",
        f"the command as given, [vx, vy, wz] in the heading frame (x forward, y left; wz "
        f"counter-clockwise), before clipping; {_MPC}",
        required=False,
    ),
    "v_ref": Field(
        ("K", 2),
        "m/s",
        f"world-frame reference the MPC planned with (the command clipped to the envelope); {_MPC}",
        required=False,
    ),
    "yaw": Field(
        ("K",),
        "rad",
        f"planned heading ψ_k (world frame, counter-clockwise from +x, not wrapped); {_MPC}",
        required=False,
    ),
    "feet": Field(("K", 4, 2), "m", "planar contact points, report leg order (swing: moving)"),
    "stance": Field(("K", 4), "-", "True when the leg stands", kind="bool"),
    "mpc_time": Field(("K",), "s", f"MPC setup + solve wall time; {_MPC}", required=False),
    "jerk": Field(("K", 2), "m/s³", "constant CoM jerk u_k over [t_k, t_k + Δt)"),
    "push_acc": Field(("K", 2), "m/s²", "external push acceleration F/m over the interval"),
    "footholds": Field(
        ("K", 4, 2),
        "m",
        f"foothold per leg (lift-off point while swinging); {_MPC}",
        required=False,
    ),
    "recovered": Field(
        ("K",), "-", f"plan from the soft (recovery) QP; {_MPC}", kind="bool", required=False
    ),
    "slack": Field(("K",), "m", f"largest support violation of that plan; {_MPC}", required=False),
    "dt": Field((), "s", "knot spacing Δt"),
}

#: Keys holding one row per knot (all but ``dt``).
ROW_KEYS = tuple(k for k in SCHEMA if k != "dt")


@dataclass(frozen=True)
class ExecutedTrajectory:
    """Content of ``trajectory.npz`` (K knots); the fields are the keys of :data:`SCHEMA`.

    Attributes:
        t: (K,) knot times (s).
        com, com_vel, com_acc: (K, 2) planar CoM state at the knots (m, m/s, m/s²).
        zmp: (K, 2) ZMP of the cart-table model (m).
        feet: (K, 4, 2) planar feet, report order (interpolated for a swinging leg) (m).
        stance: (K, 4) bool, True when the leg stands.
        jerk: (K, 2) constant CoM jerk over [t_k, t_k + Δt) (m/s³).
        push_acc: (K, 2) external acceleration over the same interval (m/s²).
        dt: knot spacing Δt (s).
        cmd: (K, 3) the command as given, ``[vx, vy, wz]`` in the heading frame (m/s, m/s,
            rad/s), or None (not walked by the MPC, or a file written before ``cmd`` existed).
        v_ref: (K, 2) world-frame reference the MPC planned with, the command clipped to the
            envelope (m/s), or None (not walked by the MPC).
        yaw: (K,) planned heading ψ_k (rad, world frame), or None (not walked by the MPC, or a
            file written before ``yaw`` existed: heading 0).
        mpc_time: (K,) MPC wall time per knot (s), or None.
        footholds: (K, 4, 2) footholds (lift-off point while swinging) (m), or None.
        recovered: (K,) bool, plan from the recovery QP, or None.
        slack: (K,) largest support violation of that plan (m), or None.
        zmp_shift: (K, 2) ZMP shift of the swinging legs in the plan's model (m): the model's
            ZMP is ``zmp + zmp_shift`` (``zmp_model="swing_legs"``); None for the cart-table
            model.
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    jerk: np.ndarray
    push_acc: np.ndarray
    dt: float
    cmd: np.ndarray | None = None
    v_ref: np.ndarray | None = None
    yaw: np.ndarray | None = None
    mpc_time: np.ndarray | None = None
    footholds: np.ndarray | None = None
    recovered: np.ndarray | None = None
    slack: np.ndarray | None = None
    zmp_shift: np.ndarray | None = None

    @property
    def n_knots(self) -> int:
        return int(self.t.shape[0])

    @property
    def t_end(self) -> float:
        """End of the last executed interval, t_{K-1} + Δt."""
        return float(self.t[-1] + self.dt)

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-knot arrays of the file (keys of :data:`ROW_KEYS` that are known)."""
        return {k: getattr(self, k) for k in ROW_KEYS if getattr(self, k) is not None}

    def validate(self) -> None:
        """Raise ParameterError naming the first array of wrong shape or with NaN."""
        try:
            check = {k: np.asarray(v) for k, v in self.arrays().items()}
            check_shapes("trajectory", check, SCHEMA)
        except RunFileError as exc:
            raise ParameterError(str(exc)) from None
        finite = (
            "com",
            "com_vel",
            "com_acc",
            "zmp",
            "feet",
            "jerk",
            "push_acc",
            "cmd",
            "v_ref",
            "yaw",
        )
        for name in finite:
            value = getattr(self, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise ParameterError(f"trajectory {name} must be finite (no NaN or inf)")
        if not np.all(np.isfinite(self.t)) or np.any(np.diff(self.t) <= 0):
            raise ParameterError("trajectory t must be finite and strictly increasing")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ParameterError(f"dt must be > 0 s, got {self.dt!r}")


def trajectory_path(run_dir: Path | str) -> Path:
    """``run_dir/trajectory.npz``."""
    return Path(run_dir) / FILE_NAME


def write_trajectory(run_dir: Path | str, traj: ExecutedTrajectory) -> Path:
    """Validate ``traj`` and write ``run_dir/trajectory.npz`` atomically; return its path."""
    traj.validate()
    arrays = {**traj.arrays(), "dt": np.array(float(traj.dt))}
    return write_npz(trajectory_path(run_dir), arrays, FORMAT_VERSION)


def read_trajectory(run_dir: Path | str) -> ExecutedTrajectory:
    """Content of ``run_dir/trajectory.npz``.

    Raises:
        RunFileError: missing, truncated or not an .npz; no or another ``format_version``;
            a required key missing; a wrong shape; non-finite or non-increasing values.
    """
    path = trajectory_path(run_dir)
    a = read_npz(path, SCHEMA, FORMAT_VERSION, hint=" (run 'centauro-gait walk' first)")
    kw = {k: np.asarray(v, dtype=bool if SCHEMA[k].kind == "bool" else float) for k, v in a.items()}
    kw["dt"] = float(kw["dt"])
    traj = ExecutedTrajectory(**kw)
    try:
        traj.validate()
    except ParameterError as exc:
        raise RunFileError(path, str(exc)) from None
    return traj
