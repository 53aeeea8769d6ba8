"""Parameters of the MuJoCo physics check (:class:`SimParams`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from .balance import WbidParams

#: Controller of the playback (see :class:`SimParams`).
Controller = Literal["wbid", "pd"]
#: Force distribution of the ``"pd"`` feed-forward.
Distribution = Literal["qp", "lsq"]
#: MuJoCo friction cone.
Cone = Literal["pyramidal", "elliptic"]
#: Collision shape of the wheels.
WheelGeom = Literal["cylinder", "sphere"]
#: Source of the measured CoM acceleration of the closed loop (see :class:`SimParams`).
ComAcc = Literal["forces", "plan"]
#: Source of the closed loop's base and CoM state (see :class:`SimParams`).
Estimator = Literal["exact", "legs"]
#: What the closed loop's MPC gets besides the CoM state (see :class:`SimParams`).
PlannerFeedback = Literal["state", "measured"]


@dataclass(frozen=True)
class SimParams:
    """Parameters of the MuJoCo check (validated on construction).

    Attributes:
        timestep: MuJoCo step (s); the reference rate must be an integer multiple of 1/timestep.
        kp_leg, kd_leg: PD gains of the 20 leg joints (N·m/rad, N·m·s/rad).
        kp_upper, kd_upper: PD gains of torso, arms and head.
        kp_wheel, kd_wheel: gains of the wheel lock (reference 0).
        kp_steer, kd_steer: PD gains (N·m/rad, N·m·s/rad) of the four ankle-yaw (steering)
            joints toward the reference's angle, acting on top of the ``"wbid"`` controller's
            torque (0: pure torque control, as before). The URDF's wheel is a cylinder, whose
            line contact resists a spin of the wheel on the floor by friction at its two edges;
            the balance QP's point contact does not model that, and its posture task alone let
            a loaded stance wheel turn about the vertical (on the 1 m circle in closed loop the
            FL wheel turned by 0.66 rad in one stance, its tyre edge scrubbing 23 mm).
            :func:`.closed_loop.closed_loop_params` sets 300 / 5.
        feedforward: Add the inverse-dynamics torques τ_ff (else PD only).
        load_ramp: Time (s) over which a wheel's planned load fades in after touchdown and
            out before lift-off in the force distribution of the feed-forward.
        tangential_weight: Weight of the tangential components relative to the normal one in
            the least-norm force distribution (> 1 favours vertical forces).
        distribution: ``"qp"``: forces with f_z ≥ 0 inside the friction pyramid of
            ``friction_ff`` (the base wrench is then matched in the least-squares sense when
            the plan needs pulling or sliding forces); ``"lsq"``: plain least norm (exact base
            wrench, forces of any sign).
        friction_ff: Friction coefficient of the pyramid of the ``"qp"`` distribution.
        wheel_geom: ``"cylinder"`` (the URDF's collision cylinder) or ``"sphere"``.
        friction: Sliding friction coefficient of the floor and the wheels.
        cone, impratio: MuJoCo friction cone and ratio of frictional to normal constraint
            impedance (MuJoCo's defaults; the outcome on ``report`` depends on them, see
            docs/sim.md).
        noslip_iterations: MuJoCo's no-slip post-solver iterations (0: off).
        apply_pushes: Apply the scenario's pushes (summary.json) at the CoM.
        max_tilt: Fall if the base z axis is more than this (rad) off the PLANNED base z axis
            (the IK itself tilts the base by up to ≈11° on ``report``); 10°, issue 19's
            criterion of a fall (it was 20° before, so a walk tilted 10-20° off was reported
            as standing).
        max_height_error: Fall if the base height leaves plan ± this (m); 0.1 m, issue 19's
            criterion (0.15 m before).
        stop_on_fall: End the simulation when a fall is detected.
        contact_threshold: A wheel is "in contact" above this normal force (N).
        slip_grace: Slip is measured from this time (s) after a planned touchdown on.
        duration: Only simulate the first ``duration`` seconds (None: whole file).
        controller: ``"wbid"``: the whole-body inverse-dynamics QP of
            :mod:`centauro_gait.physics.balance` (feedback on the measured CoM, base orientation and
            wheels; the PD actuators of all joints but the wheels get zero gains);
            ``"pd"``: joint PD + inverse-dynamics feed-forward of the plan (open loop on
            the base; the figures of docs/sim.md before the controller existed).
        wbid: Gains and weights of the ``"wbid"`` controller.
        com_acc: Closed loop (:mod:`centauro_gait.physics.closed_loop`): the CoM acceleration
            given to the MPC, ``"forces"``: Σ f_xy / m of the measured wheel forces averaged
            over ``acc_window``; ``"plan"``: the acceleration the running plan asks for.
        acc_window: Averaging window (s) of ``com_acc="forces"``.
        com_integral: Closed loop: time constant (s) of the integral action on the CoM error
            to the plan (offset-free tracking, :mod:`centauro_gait.physics.closed_loop`);
            0 disables it.
        force_observer: Closed loop: time constant (s) of the low-pass estimate of the
            contact-model mismatch (measured minus planned horizontal wheel forces, divided
            by m) subtracted from the controller's CoM acceleration reference; 0 disables it.
        drift_observer: Closed loop: time constant (s) of the integral estimate of the CoM
            acceleration the plan misses (from the measured CoM velocity minus the one the
            previous plan predicted, every MPC step), added to the controller's CoM acceleration
            reference; 0 disables it.
        drift_max: Closed loop: bound (m/s², per axis) of that estimate, so that a push, which
            the planner must answer with its footsteps, is not absorbed by it.
        noise_pos, noise_vel: Closed loop, realism (off by default): standard deviation of the
            Gaussian noise on the measured base position and CoM (m) and on the base linear
            velocity and CoM velocity (m/s) the controllers and the MPC get, drawn every tick.
        delay: Closed loop, realism (off by default): the controllers and the MPC get the
            measured state of ``delay`` s ago (a multiple of ``timestep``).
        noise_seed: Seed of the noise.
        estimator: Closed loop, realism (``"exact"`` by default): where the base position and
            linear velocity and the CoM the controllers and the MPC get come from.
            ``"exact"``: MuJoCo's state; ``"legs"``: estimated from the joint encoders, the
            base IMU (orientation and gyro) and the contact flags by leg odometry
            (:class:`~centauro_gait.physics.estimator.LegOdometry`), as on the robot.
        estimator_tau: ``estimator="legs"``: time constant (s) of the complementary filter of
            the base velocity (the IMU's acceleration integrated, pulled towards the legs'
            velocity); 0: the legs' velocity alone.
        planner_feedback: Closed loop: ``"state"`` (default): the MPC gets the measured CoM
            state only, its clock advances by Δt and every touchdown happens as planned;
            ``"measured"``: also the measured time, the wheels' contact flags (normal force
            above :data:`~centauro_gait.physics.estimator.CONTACT_FORCE` in one of the last
            ``contact_debounce`` ticks: a standing wheel's force dips for a tick or two) and
            the wheels' positions, so late and early
            touchdowns and the footholds follow the simulation
            (:mod:`centauro_gait.planning.realtime`).
        contact_debounce: Ticks over which a wheel's contact flag holds (``"measured"``).
        state_gain: Closed loop: gain L ∈ (0, 1] of the MPC's observer of the planar CoM
            velocity, ĉ̇ = ċ_pred + L (ċ_meas − ċ_pred) with ċ_pred the running plan's
            velocity at this knot (a Luenberger observer whose model is the cart-table plan
            itself); 1: the measured velocity as it is.
    """

    timestep: float = 0.001
    kp_leg: float = 5000.0
    kd_leg: float = 50.0
    kp_upper: float = 300.0
    kd_upper: float = 5.0
    kp_wheel: float = 2000.0
    kd_wheel: float = 10.0
    kp_steer: float = 0.0
    kd_steer: float = 0.0
    feedforward: bool = True
    load_ramp: float = 0.1
    tangential_weight: float = 10.0
    distribution: Distribution = "qp"
    friction_ff: float = 0.5
    wheel_geom: WheelGeom = "cylinder"
    friction: float = 0.8
    cone: Cone = "pyramidal"
    impratio: float = 1.0
    noslip_iterations: int = 0
    apply_pushes: bool = True
    max_tilt: float = math.radians(10.0)
    max_height_error: float = 0.10
    stop_on_fall: bool = True
    contact_threshold: float = 1.0
    slip_grace: float = 0.05
    duration: float | None = None
    controller: Controller = "wbid"
    wbid: WbidParams = field(default_factory=WbidParams)
    com_acc: ComAcc = "forces"
    acc_window: float = 0.01
    com_integral: float = 0.5
    force_observer: float = 0.1
    drift_observer: float = 0.0
    drift_max: float = 0.1
    noise_pos: float = 0.0
    noise_vel: float = 0.0
    delay: float = 0.0
    noise_seed: int = 0
    estimator: Estimator = "exact"
    estimator_tau: float = 0.02
    planner_feedback: PlannerFeedback = "state"
    contact_debounce: int = 5
    state_gain: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "controller":
                if v not in ("pd", "wbid"):
                    raise ParameterError(f"controller must be 'pd' or 'wbid', got {v!r}")
            elif f.name == "wbid":
                if not isinstance(v, WbidParams):
                    raise ParameterError(f"wbid must be a WbidParams, got {type(v).__name__}")
            elif f.name in ("feedforward", "apply_pushes", "stop_on_fall"):
                if not isinstance(v, bool):
                    raise ParameterError(f"{f.name} must be a bool, got {v!r}")
            elif f.name == "com_acc":
                if v not in ("forces", "plan"):
                    raise ParameterError(f"com_acc must be 'forces' or 'plan', got {v!r}")
            elif f.name == "distribution":
                if v not in ("qp", "lsq"):
                    raise ParameterError(f"distribution must be 'qp' or 'lsq', got {v!r}")
            elif f.name == "cone":
                if v not in ("elliptic", "pyramidal"):
                    raise ParameterError(f"cone must be 'elliptic' or 'pyramidal', got {v!r}")
            elif f.name == "planner_feedback":
                if v not in ("state", "measured"):
                    raise ParameterError(
                        f"planner_feedback must be 'state' or 'measured', got {v!r}"
                    )
            elif f.name == "contact_debounce":
                if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                    raise ParameterError(f"contact_debounce must be an int >= 1, got {v!r}")
            elif f.name == "estimator":
                if v not in ("exact", "legs"):
                    raise ParameterError(f"estimator must be 'exact' or 'legs', got {v!r}")
            elif f.name == "noise_seed":
                if not isinstance(v, int) or isinstance(v, bool):
                    raise ParameterError(f"noise_seed must be an int, got {v!r}")
            elif f.name == "noslip_iterations":
                if not (isinstance(v, int) and v >= 0):
                    raise ParameterError(f"noslip_iterations must be an int >= 0, got {v!r}")
            elif f.name == "wheel_geom":
                if v not in ("cylinder", "sphere"):
                    raise ParameterError(f"wheel_geom must be 'cylinder' or 'sphere', got {v!r}")
            elif f.name == "duration":
                if v is not None and not (np.isfinite(v) and v > 0):
                    raise ParameterError(f"duration must be > 0 s or None, got {v!r}")
            elif f.name in (
                "load_ramp",
                "kp_steer",
                "kd_steer",
                "slip_grace",
                "contact_threshold",
                "com_integral",
                "force_observer",
                "drift_observer",
                "drift_max",
                "noise_pos",
                "noise_vel",
                "delay",
                "estimator_tau",
            ):
                if not (np.isfinite(v) and v >= 0):
                    raise ParameterError(f"{f.name} must be a finite number >= 0, got {v!r}")
            elif not (np.isfinite(v) and v > 0):
                raise ParameterError(f"{f.name} must be a finite number > 0, got {v!r}")
        n_delay = self.delay / self.timestep
        if abs(n_delay - round(n_delay)) > 1e-6:
            raise ParameterError(
                f"delay must be a multiple of timestep = {self.timestep!r} s, got {self.delay!r}"
            )
        if not 0 < self.state_gain <= 1:
            raise ParameterError(f"state_gain must be in (0, 1], got {self.state_gain!r}")
        if self.timestep > 0.002:
            raise ParameterError(f"timestep must be in (0, 0.002] s, got {self.timestep!r}")
