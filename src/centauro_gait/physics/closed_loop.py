"""Closed-loop walking in MuJoCo: the MPC re-plans from the simulated robot's measured state.

``centauro-gait walk --scenario S --out DIR --physics`` (:func:`walk_physics`). One loop at the
control rate 1/δt (1 kHz, the MuJoCo step):

1. **measure** the simulated robot (:class:`~.loop.Recording`: configuration, CoM, wheel
   forces); detect a fall (base tilt / height off the IK's configuration, a non-wheel body on
   the floor: :func:`~.loop.fall_reason`);
2. every Δt (the MPC period, D2.6 Table 1: 0.05 s): the **MPC** plans from the measured planar
   CoM state x = (c, ċ, c̈) (:meth:`measured_state`) with the scenario's velocity reference,
   and its plan becomes the reference (:class:`~centauro_gait.wholebody.online.OnlineReferences`);
3. the **whole-body IK** (:mod:`centauro_gait.wholebody.ik`, the same hierarchical QP as the
   offline transfer) takes one 1 ms step on the latest references from its own configuration
   (a kinematic reference, as on the robot: it never jumps to the measured state);
4. the **balance controller** (:mod:`.balance`, ``wbid``) computes the torques from the measured
   state and the references (CoM of the plan, base orientation and posture of the IK, swing
   wheels, load shares and stance of the plan), and MuJoCo steps.

Measured CoM state: position and velocity are MuJoCo's whole-body CoM (``subtree_com`` and
``subtree_linvel`` of the pelvis); the acceleration is Newton's law with the measured wheel
forces, c̈_xy = Σ_j f_xy,j / m, averaged over the last ``SimParams.acc_window`` s
(``com_acc="forces"``; the floor forces are all a force-sensing robot knows of — a push does
not enter it, its effect enters through ċ), or the acceleration the previous plan asked for
at this time (``com_acc="plan"``, the default of :func:`closed_loop_params`). The MPC plans from
the measured position and the velocity ċ_pred + L (ċ − ċ_pred) (``SimParams.state_gain`` = L;
0.7 in :func:`closed_loop_params`), ċ_pred the running plan's velocity now; ``trajectory.npz``
holds the measured state.

Offset-free CoM tracking: the balance controller tracks c_plan − b with
ḃ = (c − c_plan)/``SimParams.com_integral`` (integral action). Without it a steady CoM error of
the controller (≈ 3 mm ahead of the plan when standing, the compromise of its CoM, posture and
stance-wheel tasks) becomes a drift in closed loop: every re-plan starts from the measured CoM,
so the reference moves by that error every Δt (measured: 6 cm/s, the robot fell within 2 s).

Contact-model mismatch: the wheel forces MuJoCo produces differ from the ones the balance QP
planned (its point contact on the rolling wheel vs MuJoCo's cylinder): standing, their
horizontal sum was ≈ 35 N (0.3 m/s² on the CoM) forward of the QP's at every step, which the
re-planning MPC saw as a velocity surplus of ≈ 10 mm/s per Δt and turned into a growing sway.
The loop low-passes (time constant ``SimParams.force_observer``) the difference of the measured
and the planned horizontal wheel forces divided by m and subtracts it from the controller's CoM
acceleration reference. It is measured by the force sensors, so a push enters it only through
the wheels' reaction to it: measured on ``report`` (1 cm, 60 N × 0.3 s in −y, a debug run of
tests/physics/test_closed_loop.py's push) the observer moved 0.13 m/s² against the push, while
the drift observer (:mod:`.observers`) took part of the push for a model offset.

Turning walks (issue 18): the MPC gets the command as in the open-loop runner (the segment's
[vx, vy, wz] or the path follower's, the yaw rate clipped to the turning envelope,
:meth:`ClosedLoop.command`); the online references carry the running plan's heading
(``RefSample.yaw``, ``dyaw``) and the IK's heading task follows it; the balance controller's
tasks are all in the world frame and its base-orientation reference is the IK's configuration,
which carries the heading. A walk without a yaw rate runs exactly as before (2-vector command,
no heading task).

Pushes of the scenario act in the physics only (a force at the CoM, :func:`~.loop.apply_push`).
The planner never knows them; the balance controller knows a push while it acts if the push says
``known = true`` (:class:`~centauro_gait.scenario.Push`), or every push with
``SimParams.wbid.known_push`` (its default for ``simulate`` is True; :func:`closed_loop_params`,
the default of the closed loop, sets it False).

State estimation (``SimParams.estimator``): ``"exact"`` gives the controllers and the MPC
MuJoCo's base state and CoM; ``"legs"`` estimates them from what the robot's sensors give (joint
encoders, the base IMU's orientation and gyro, the contact flags of the wheels' force sensors:
:class:`~.estimator.LegOdometry`).

The files are those of a walk with ``--ik`` and a ``simulate``: ``trajectory.npz`` (one row per
MPC step: the measured state the MPC planned from, the plan's first jerk, its footholds, the
push that acted), ``summary.json`` (its velocity-tracking figures are thus on the measured CoM
velocity), ``joints.npz`` (the IK's 1 kHz output), ``sim.npz`` and
``sim_summary.json`` (with the timing of the loop, ``closed_loop``).
"""

# Over the ~450-line guide (~590 lines): one loop class whose measure (sensing, estimation,
# measured feedback) / MPC / IK / control steps share the loop's state (sensor buffers, the
# observers, the estimator, the records); split, they would pass it all around. The estimator
# itself (physics/estimator.py) and the observers (physics/observers.py) are their own modules.

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..exceptions import InfeasibleQPError, ParameterError, WbidError
from ..planning.cart_table import zmp_matrix
from ..planning.follower import PathFollower
from ..planning.multibody import knot_shift
from ..planning.params import Params
from ..planning.registry import make_planner
from ..planning.solve.backends import DEFAULT_SOLVER
from ..runs.trajectory import ROW_KEYS
from ..scenario import Scenario
from ..walk.runner import Trajectory, knot_row, stack_rows, turn_rate_bound, waypoint_figures
from ..wholebody.ik import IKParams, TaskTargets, WholeBodyIK
from ..wholebody.online import OnlineReferences, RefSample
from ..wholebody.posture import converge, initial_posture
from ..wholebody.robot import Robot, load_robot
from .balance import WbidInput, WholeBodyID
from .estimator import CONTACT_FORCE, LegOdometry
from .loop import ContactProbe, Recording, apply_push, fall_reason
from .mjcf import build_model, import_mujoco
from .motion import PlannedMotion
from .observers import drift_update
from .params import SimParams
from .records import ClosedLoopResult, JointRecord, empty_reference


class ClosedLoop:
    """The loop of the module doc, set up for one scenario (see :func:`run_closed_loop`)."""

    def __init__(
        self,
        scenario: Scenario,
        sim: SimParams,
        params: Params,
        planner: str,
        solver: str,
        robot: Robot,
        ik_params: IKParams | None,
        lift_height: float,
    ) -> None:
        import pinocchio as pin

        self.pin = pin
        self.mujoco = mujoco = import_mujoco()
        self.scenario, self.sim, self.p, self.robot = scenario, sim, params, robot
        self.tick = sim.timestep
        self.n_mpc = int(round(params.dt / self.tick))
        if self.n_mpc < 1 or abs(self.n_mpc * self.tick - params.dt) > 1e-9:
            raise ParameterError(
                f"timestep must divide the MPC period dt = {params.dt!r} s, got {self.tick!r}"
            )
        self.N = int(np.floor(scenario.duration / self.tick + 1e-9))
        if scenario.turns and planner != "joint":
            raise ParameterError(
                f"scenario {scenario.name!r} turns (a yaw rate or a path): only the joint planner "
                f"plans a heading, got planner={planner!r}"
            )
        self.mpc = make_planner(planner, params, solver)
        ikp = replace(ik_params if ik_params is not None else closed_loop_ik(), dt=self.tick)
        L, W, h = params.stance_length, params.stance_width, params.h
        q0, posture, _ = initial_posture(robot, L, W, h, com_xy=(0.0, 0.0), params=ikp)
        self.ik = WholeBodyIK(robot, ikp, posture)
        feet0 = np.column_stack([self.mpc.feet, np.zeros(4)])
        first = TaskTargets(np.array([0.0, 0.0, h]), np.zeros(3), feet0, np.zeros((4, 3)))
        self.q_ik, _, _ = converge(self.ik, q0, first, tol=1e-9)
        self.ik.reset_wheel_axles()
        self.v_prev = np.zeros(robot.nv)
        self.sm = build_model(robot, sim)
        # the steering PD's actuators and their references' indices in q (constant)
        self.steer_act, self.steer_q = self.sm.pd_act[self.sm.steer], self.sm.pin_q[self.sm.steer]
        self.ff_tau = self.sm.pin_v - 6  # the torques of the motor actuators (constant)
        self.d = mujoco.MjData(self.sm.model)
        from .loop import place_on_floor

        self.z_offset = place_on_floor(mujoco, robot, self.sm, self.d, self.q_ik, self.v_prev)
        self.dz = np.array([0.0, 0.0, self.z_offset])
        self.wb = WholeBodyID(robot, sim.wbid)
        nj = robot.nv - 6
        self.ref = empty_reference(self.N, nj)
        self.rec = Recording.empty(self.N, robot.nq, nj, True)
        self.probe = ContactProbe.of(mujoco, self.sm)
        self.joints = JointRecord(self.N, robot.nq, robot.nv)
        self.refs = OnlineReferences(
            params, self.mpc.feet.copy(), np.zeros(2), self.tick, lift_height, sim.load_ramp
        )
        self.grace = int(round(sim.slip_grace / self.tick))
        self.n_acc = max(1, int(round(sim.acc_window / self.tick)))
        self.Cz = zmp_matrix(params.omega)
        self.turns = scenario.turns
        self.follower = (
            PathFollower(scenario.waypoints, scenario.follower) if scenario.waypoints else None
        )
        self.wz_bound = turn_rate_bound(params)
        self.rows: dict[str, list] = {k: [] for k in ROW_KEYS}
        self.t_ik, self.t_wbid, self.t_mj, self.t_tick, self.t_mpc = [], [], [], [], []
        self.t_meas: list[float] = []  # the measurement's share of t_mj
        self.qp_size = (0, 0, 0)
        self.bias = np.zeros(2)  # integral of the CoM error to the plan / com_integral (m)
        self.acc_offset = np.zeros(2)  # low-passed (measured - QP) wheel forces / m (m/s²)
        self.drift = np.zeros(2)  # integral estimate of the acceleration the plan misses (m/s²)
        self.rng = np.random.default_rng(sim.noise_seed)
        self.odometry: LegOdometry | None = None  # SimParams.estimator = "legs"
        self.n_delay = int(round(sim.delay / self.tick))
        self.n_buf = self.n_delay + 1  # ring buffer of the sensed states
        self.buf_q = np.zeros((self.n_buf, robot.nq))
        self.buf_v = np.zeros((self.n_buf, robot.nv))
        self.buf_c = np.zeros((self.n_buf, 3))
        self.buf_dc = np.zeros((self.n_buf, 3))

    # ------------------------------------------------------------------ measurement
    def sense(self, i: int, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The sensors at tick i: (q, v) the controllers get, with the realism switches of
        :class:`SimParams` (``noise_pos``/``noise_vel``: Gaussian noise (1σ) on the base position
        and linear velocity, the same draw on the CoM the MPC gets; ``delay``: the controllers
        get the measurement of ``delay`` s ago). Stores the CoM position and velocity."""
        m, d, root = self.sm.model, self.d, self.sm.root_body
        self.mujoco.mj_subtreeVel(m, d)
        c, dc = d.subtree_com[root].copy(), d.subtree_linvel[root].copy()
        q, v = q.copy(), v.copy()
        if self.sim.estimator == "legs":  # base and CoM from encoders, IMU and contact flags
            q, v, c, dc = self.estimate(i, q, v)
        if self.sim.noise_pos > 0 or self.sim.noise_vel > 0:
            n_p = self.rng.normal(0.0, self.sim.noise_pos, 3)
            n_v = self.rng.normal(0.0, self.sim.noise_vel, 3)
            c, dc = c + n_p, dc + n_v
            quat = q[3:7] / np.linalg.norm(q[3:7])
            R = self.pin.Quaternion(quat).toRotationMatrix()
            q[:3] += n_p
            v[:3] += R.T @ n_v  # the free-flyer's linear velocity is in the base frame
        k = i % self.n_buf
        self.buf_q[k], self.buf_v[k], self.buf_c[k], self.buf_dc[k] = q, v, c, dc
        j = max(0, i - self.n_delay) % self.n_buf
        return self.buf_q[j].copy(), self.buf_v[j].copy()

    def estimate(self, i: int, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
        """``SimParams.estimator = "legs"``: (q, v, c, ċ) of :class:`~.estimator.LegOdometry`
        from the joint part of (q, v) (encoders), the base orientation and angular velocity
        (IMU) and the wheels' contact flags (normal force above
        :data:`~.estimator.CONTACT_FORCE`); the robot starts standing where it was placed."""
        if self.odometry is None:
            tau = self.sim.estimator_tau
            self.odometry = LegOdometry(self.robot, q, np.ones(4, dtype=bool), tau_vel=tau)
        stance = self.rec.contact_forces[i, :, 2] > CONTACT_FORCE
        acc = self.d.qacc[:3].copy()  # the free joint's linear acceleration (world; the IMU's)
        return self.odometry.update(q[3:7], v[3:6], q[7:], v[6:], stance, acc, self.tick)

    def measured_state(self, i: int) -> np.ndarray:
        """Planar CoM state x = (c_x, c_y, ċ_x, ċ_y, c̈_x, c̈_y) measured at tick i (the order of
        :meth:`WalkingMPC.step`: position, velocity, acceleration), through :meth:`sense`."""
        j = max(0, i - self.n_delay)
        c, dc = self.buf_c[j % self.n_buf, :2], self.buf_dc[j % self.n_buf, :2]
        if self.sim.com_acc == "forces":
            a0 = max(0, j - self.n_acc + 1)
            f = self.rec.contact_forces[a0 : j + 1, :, :2].sum(axis=1)
            ddc = f.mean(axis=0) / self.sm.mass
        else:  # the acceleration the running plan asks for now
            ddc = self.refs.com_acc_planned(i * self.tick)
        return np.r_[c, dc, ddc]

    def observe(self, i: int, c: np.ndarray) -> None:
        """Integral of the CoM error (measured CoM c) and the contact-mismatch observer."""
        if i == 0:
            return
        if self.sim.com_integral > 0:  # offset-free CoM tracking (module doc)
            err = c[:2] - self.ref.com[i - 1, :2] - self.bias
            self.bias += self.tick / self.sim.com_integral * err
        if self.sim.force_observer > 0:  # contact-model mismatch (module doc)
            rec = self.rec
            df = rec.contact_forces[i - 1, :, :2].sum(0) - rec.controller_forces[i - 1, :, :2].sum(
                0
            )
            k = self.tick / self.sim.force_observer
            self.acc_offset += k * (df / self.sm.mass - self.acc_offset)

    def observe_drift(self, dc: np.ndarray, dc_planned: np.ndarray) -> None:
        """The drift observer (:func:`drift_update`) at an MPC step: ``dc`` the measured planar
        CoM velocity, ``dc_planned`` the one the running plan predicted for now."""
        self.drift = drift_update(
            self.drift, dc, dc_planned, self.sim.drift_observer, self.sim.drift_max
        )

    # ------------------------------------------------------------------------ steps
    def mpc_step(self, i: int) -> dict | None:
        """Plan from the measured state at tick i (its velocity through the observer of
        ``SimParams.state_gain``); a ``fall`` entry if no plan was found."""
        t = i * self.tick
        x = self.measured_state(i)
        x_mpc = x.copy()
        if i > 0:
            dc_pred = self.refs.com_vel_planned(t)  # the running plan's velocity now
            if self.sim.drift_observer > 0:
                self.observe_drift(x[2:4], dc_pred)
            # the MPC's velocity observer ĉ̇ = ċ_pred + L (ċ − ċ_pred): the step-to-step
            # scatter of the measurement is damped; a steady error e of the prediction leaves
            # the estimate about e (1 − L)/L off the measurement (L = 0.7: 0.43 e)
            x_mpc[2:4] = dc_pred + self.sim.state_gain * (x[2:4] - dc_pred)
        cmd, v = self.command(t, x)
        r0 = self.mpc.heading.rate if self.turns else 0.0
        t0 = time.perf_counter()
        try:
            plan = self.mpc.step(x_mpc, v, **self.planner_measurement(i))
        except InfeasibleQPError as exc:
            return {"t": t, "reason": f"the MPC found no plan: {exc}", "kind": "solver"}
        self.t_mpc.append(time.perf_counter() - t0)
        if not self.rows["t"]:
            self.qp_size = self.mpc.qp_size
        rates = (r0, self.mpc.heading.rate) if self.turns else None
        self.refs.new_plan(t, plan, rates)
        feet, stance = self.mpc.foot_positions(plan, t)
        acc = self.scenario.push_force(t, t + self.p.dt) / self.p.mass
        shift = knot_shift(self.p, plan.phase, plan.com[0], plan.v_ref, plan.footholds[:, 0])
        row = knot_row(t, x, self.Cz @ x, cmd, plan, feet, stance, acc, shift)
        for key, value in row.items():
            self.rows[key].append(value)
        return None

    def planner_measurement(self, i: int) -> dict:
        """``SimParams.planner_feedback = "measured"``: the time, contacts and footholds of the
        measurement at tick i (``delay`` s old) for :meth:`WalkingMPC.step`; else nothing."""
        if self.sim.planner_feedback != "measured":
            return {}
        j = max(0, i - self.n_delay)
        a = max(0, j - self.sim.contact_debounce + 1)
        contacts = (self.rec.contact_forces[a : j + 1, :, 2] > CONTACT_FORCE).any(axis=0)
        return {"t": j * self.tick, "contacts": contacts, "footholds": self.rec.wheel_pos[j, :, :2]}

    def command(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(command as given [vx, vy, wz] (``trajectory.npz`` ``cmd``), what the MPC gets) at
        time t from the measured state x, as the open-loop runner: the segment's command, or
        the path follower's from the measured CoM and the planned heading; the yaw rate clipped
        to the turning envelope (:func:`~centauro_gait.walk.runner.turn_rate_bound`). A walk
        that does not turn gives the MPC the 2-vector [vx, vy]."""
        if not self.turns:
            v = self.scenario.v_ref(t)
            return np.array([v[0], v[1], 0.0]), v
        if self.follower is None:
            cmd = self.scenario.command(t)
        else:
            cmd = self.follower.command(t, x[0:2], self.mpc.heading.psi)
        wz = float(np.clip(cmd[2], -self.wz_bound, self.wz_bound))
        return cmd, np.array([cmd[0], cmd[1], wz])

    def ik_step(self, i: int, r: RefSample) -> None:
        """One IK step on the references of tick i; fills row i of the controller reference."""
        dt = self.tick
        com_ff = r.dcom + 0.5 * dt * r.ddcom  # secant of the reference over the step, O(δt²)
        feet_ff = r.dfeet + 0.5 * dt * r.ddfeet
        target = TaskTargets(r.com, com_ff, r.feet, feet_ff, r.stance)
        if self.turns:  # the heading task of the IK (else none: straight walks as before)
            target.yaw, target.yaw_rate = r.yaw, r.dyaw
        t0 = time.perf_counter()
        x, info = self.ik.solve(self.q_ik, target)
        q_next, v = self.ik.integrate(self.q_ik, x)
        self.t_ik.append(time.perf_counter() - t0)
        J = self.joints
        J.q[i], J.v[i] = self.q_ik, v
        J.com_ref[i], J.feet_ref[i], J.stance[i] = r.com, r.feet, r.stance
        J.com[i], J.feet[i] = r.com - info.com_error, r.feet - info.feet_error
        J.knee[i], J.step_time[i] = info.knee_distance, self.t_ik[-1]
        ref = self.ref
        # the balance controller tracks the running plan itself (see the module doc)
        ref.com[i], ref.dcom[i], ref.ddcom[i] = r.plan_com[0] + self.dz, *r.plan_com[1:]
        ref.com[i, :2] -= self.bias
        ref.ddcom[i, :2] += self.drift - self.acc_offset
        ref.feet[i], ref.dfeet[i], ref.ddfeet[i] = r.feet + self.dz, r.dfeet, r.ddfeet
        vp = self.v_prev if i > 0 else v
        vbar = 0.5 * (vp + v)
        quat = self.q_ik[3:7]
        quat = quat / math.sqrt(quat.dot(quat))  # np.linalg.norm's value, without its checks
        ref.rot[i] = self.pin.Quaternion(quat).toRotationMatrix()
        ref.omega[i] = ref.rot[i] @ vbar[3:6]
        ref.domega[i] = (ref.omega[i] - ref.omega[i - 1]) / dt if i > 0 else 0.0
        ref.qj[i], ref.vj[i], ref.aj[i] = self.q_ik[7:], vbar[6:], (v - vp)[6:] / dt
        self.q_ik, self.v_prev = q_next, v

    def control_step(self, i: int, q, v, r: RefSample) -> None:
        """The balance controller's torques for [t_i, t_{i+1}) and the MuJoCo step."""
        t = i * self.tick
        f_push = self.scenario.push_force(t, t + self.tick)
        t0 = time.perf_counter()
        inp = WbidInput(
            q=q,
            v=v,
            ref=self.ref,
            i=i,
            stance=r.stance,
            load=r.load,
            anchor_on=r.ticks_in_stance >= self.grace,
            f_push=f_push
            if self.sim.wbid.known_push
            else self.scenario.push_force(t, t + self.tick, known_only=True),
        )
        tau, self.rec.controller_forces[i] = self.wb.control(inp)
        self.t_wbid.append(time.perf_counter() - t0)
        sm, d = self.sm, self.d
        d.ctrl[sm.pd_act] = 0.0  # the wheels' stiff PD lock (reference 0) acts on top,
        # and the steering PD (SimParams.kp_steer) toward the IK's angle of this tick
        d.ctrl[self.steer_act] = self.joints.q[i, self.steer_q]
        d.ctrl[sm.ff_act] = tau[self.ff_tau]
        apply_push(sm, d, f_push)
        t1 = time.perf_counter()
        # the position and velocity stages of this state were computed by run's mj_forward
        # (nothing since changed qpos or qvel): finish the step from the actuation on
        self.mujoco.mj_step2(sm.model, d)
        self.t_mj[-1] += time.perf_counter() - t1
        self.rec.tau[i] = d.qfrc_actuator[sm.mj_v]

    def run(self, progress: bool = False) -> dict | None:
        """Walk the scenario; the ``fall`` entry (None: walked to the end)."""
        it = range(self.N)
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc=f"closed loop {self.scenario.name}", unit="ms", mininterval=0.5)
        m, d = self.sm.model, self.d
        for i in it:
            t0 = time.perf_counter()
            self.mujoco.mj_forward(m, d)
            t1 = time.perf_counter()
            q, v = self.rec.record(i, self.sm, d, self.probe)
            self.t_mj.append(time.perf_counter() - t0)
            self.t_meas.append(self.t_mj[-1] - (t1 - t0))
            q_c, v_c = self.sense(i, q, v)
            self.observe(i, self.buf_c[max(0, i - self.n_delay) % self.n_buf])
            other = self.rec.other_contact[i]
            reason = fall_reason(q, self.q_ik, self.z_offset, other, self.sim)
            if reason is not None:
                return self._stop(i, {"t": i * self.tick, "reason": reason, "kind": "fall"})
            if i % self.n_mpc == 0:
                bad = self.mpc_step(i)
                if bad is not None:
                    return self._stop(i, bad)
            r = self.refs.at(i)
            self.ik_step(i, r)
            try:
                self.control_step(i, q_c, v_c, r)
            except WbidError as exc:
                fall = {"t": i * self.tick, "reason": f"controller failed: {exc}", "kind": "fall"}
                return self._stop(i, fall)
            if not np.all(np.isfinite(d.qpos)):
                fall = {"t": i * self.tick, "reason": "simulation diverged (NaN state)"}
                return self._stop(i, {**fall, "kind": "fall"})
            self.t_tick.append(time.perf_counter() - t0)
        return None

    def _stop(self, i: int, fall: dict) -> dict:
        """End at tick i: the files hold ticks 0..i-1 (tick i was not controlled)."""
        self.rec.n = i
        return fall

    def result(self, fall: dict | None, wall: float) -> ClosedLoopResult:
        """The records of the loop as files' contents."""
        n = self.rec.n
        names = ("root_joint", *self.robot.joint_names)
        joints = self.joints.result(n, self.tick, names)
        motion = PlannedMotion(
            t=joints.t,
            q=joints.q,
            v=joints.v,
            stance=joints.stance,
            com_ref=joints.com_ref,
            feet_ref=joints.feet_ref,
            pushes=tuple((p.start, p.duration, tuple(p.force)) for p in self.scenario.pushes),
            zmp_t=np.asarray(self.rows["t"], dtype=float),
            zmp=stack_rows("zmp", self.rows["zmp"]),
            joint_names=names,
        )
        sim = self.rec.result(motion, self.sim, self.sm, fall, None)
        arr = {k: stack_rows(k, v) for k, v in self.rows.items()}
        traj = Trajectory(
            **arr,
            dt=self.p.dt,
            params=self.p,
            scenario=self.scenario,
            solver=self.mpc.solver,
            n_variables=self.qp_size[0],
            n_inequalities=self.qp_size[1],
            n_equalities=self.qp_size[2],
            fall=fall,
            extra={
                "planner": self.mpc.name,
                "physics": "closed loop (MuJoCo)",
                **({"waypoints": waypoint_figures(self.follower, arr)} if self.follower else {}),
            },
        )
        timing = {
            "ik": np.array(self.t_ik),
            "wbid": np.array(self.t_wbid),
            "mujoco": np.array(self.t_mj),
            "measure": np.array(self.t_meas),
            "tick": np.array(self.t_tick),
            "mpc": np.array(self.t_mpc),
            "wall": wall,
            "simulated": n * self.tick,
        }
        relaxed = [(i * self.tick, flag) for i, flag in self.wb.fallbacks]
        return ClosedLoopResult(traj, joints, sim, timing, list(self.refs.landed), relaxed)


def closed_loop_params(**changes) -> SimParams:
    """The default :class:`SimParams` of the closed loop: pushes unknown to the balance
    controller (``wbid.known_push = False``), its CoM task weight ``w_com`` 1000 instead of
    100: the re-planning MPC owns the CoM motion and the controller must realise it closely
    (measured on the first 7.5 s of ``report``: lateral CoM velocity error per MPC step during a
    swing 5-6 mm/s with 100, 1-2 mm/s with 1000), and the drift observer on
    (``drift_observer`` 0.5 s, ``drift_max`` 0.2 m/s², :func:`~.observers.drift_update`), and
    the MPC's state: c̈ from the running plan (``com_acc="plan"``) and the observer gain
    ``state_gain`` 0.7 on ċ (:meth:`ClosedLoop.mpc_step`). Why the last two, measured on
    ``report-margin4`` (docs/sim.md, *Closed loop*): with the measured state as it is (c̈ from
    the wheel forces) the forward segment walked 17.8 % slow; the errors of the measured state
    to the previous plan's prediction at each knot (forward segment, 12-21 s: ċ −0.4 ± 1.3
    mm/s, c̈ −7.8 ± 36 mm/s², mean ± std), added to the states of the MPC on its own cart-table
    model, reproduce that speed exactly (0.0821 m/s; without them 0.0974), while the same
    errors cost the 1 cm planner of ``report`` 0.5 % (0.0988 for 0.0993): the 4 cm margin's
    ZMP bounds leave the re-plans little room to catch such errors up. The gain 0.7, debug
    runs: forward over 3-21 s of ``report-margin4`` 6.5 % slow with 0.7, 4.6 % with 0.5, 10.4 %
    with 1 (plan acceleration in all three); on the 9 s arc of
    tests/physics/test_closed_loop_turning.py the largest stance-wheel slip 5.5 mm with 0.7 and
    with 1, 21.4 mm (FL) with 0.5. The steering PD ``kp_steer`` / ``kd_steer`` 300 / 5 holds
    the stance wheels' spin (its field's docstring); debug runs of the 30 s circle (the lead's,
    with the gain 0.5): the largest stance-wheel slip 22.7 mm (FL) without it, 4.7 mm with
    300 / 5 and 4.9 mm with 1000 / 10. ``changes``: other SimParams fields."""
    wbid = replace(SimParams().wbid, known_push=False, w_com=1000.0)
    base = {"wbid": wbid, "drift_observer": 0.5, "drift_max": 0.2}
    base |= {"kp_steer": 300.0, "kd_steer": 5.0}
    return SimParams(**{**base, "com_acc": "plan", "state_gain": 0.7, **changes})


def closed_loop_planner_params(scenario: Scenario, planner: str = "joint") -> Params:
    """The planner's :class:`Params` of the closed loop: the scenario's, for the joint MPC and
    the fixed-footstep baseline with the ZMP model ``zmp_model="swing_legs"`` (the swinging
    legs' ZMP shift, :mod:`centauro_gait.planning.multibody`, the same bound shift of the
    polygon rows (12) in both) unless the scenario sets ``zmp_model``; the NLP baseline keeps the
    cart-table model (its bilinear rows have no shift). Why: measured in closed loop
    (benchmarks/zmp_model_error.py, docs/data/zmp_model_error.json) the whole-body ZMP of the
    IK's motion is about 2 cm (median) off the cart-table ZMP while a leg swings, more than
    ``report``'s 1 cm margin; with the model ``report`` walks its 60 s (it fell at 41.56 s
    with the cart-table model). The fast path carries the shift (applied to its polygon rows
    at each step's measured state, ``CachedQPSolver._model_hi``)."""
    p = scenario.make_params()
    if planner not in ("joint", "fixed") or "zmp_model" in scenario.params:
        return p
    return p.replace(zmp_model="swing_legs")


def closed_loop_ik(**changes) -> IKParams:
    """The default :class:`IKParams` of the closed loop: the waist-orientation weight
    ``w_waist`` 0.4 instead of the report's low 0.05 (which lets "natural rotations" of the base
    arise, D2.6 Section 5). Debug runs of ``report-margin4`` (60 s, with the drift observer):
    with 0.05 and 0.2 the backward segment ran away and the robot fell (the base pitched by up
    to 16° and 14°, an angular momentum the cart-table model of the MPC does not see); 0.4, 0.55,
    0.7 walked the 60 s with the largest stance-wheel slip 11.8, 13.7, 14.4 mm and the largest
    commanded |q̈| about 420 rad/s²; with 1 the slip reached 19 mm and |q̈| 20832 rad/s² (the
    stiff waist against the IK's other level-2 tasks). ``w_posture_hip_yaw`` keeps IKParams'
    default, 0.05 on walks with a heading plan only (``hip_yaw_walks="heading"``): the 0.2 rad/s
    turn in place's slip 11.6 -> 9.7 mm, walks that do not turn bit-identical; 0.1 on every walk
    had raised the slip on walks the issues do not name (the noisy ``report-margin4`` 21.0 ->
    34.5 mm with |q̈| 280 -> 1764 rad/s², debug runs; docs/ik.md). ``changes``: other IKParams
    fields."""
    return IKParams(**{"w_waist": 0.4, **changes})


def run_closed_loop(
    scenario: Scenario,
    sim: SimParams | None = None,
    params: Params | None = None,
    planner: str = "joint",
    solver: str = DEFAULT_SOLVER,
    robot: Robot | None = None,
    progress: bool = False,
    ik_params: IKParams | None = None,
    lift_height: float = 0.1,
) -> ClosedLoopResult:
    """Walk ``scenario`` in MuJoCo with the MPC, the IK and the balance controller in one loop.

    Args:
        scenario: Velocity segments and pushes (the pushes act in the physics only).
        sim: Simulation and controller parameters (``controller`` must be ``"wbid"``;
            default :func:`closed_loop_params`).
        params: Planner parameters instead of the scenario's.
        planner: ``"joint"``, ``"fixed"`` or ``"nlp"`` (:func:`make_planner`).
        solver: The planner's QP backend.
        robot: The loaded model (default :func:`load_robot`).
        progress: Show a progress bar.
        ik_params: IK gains and weights (its ``dt`` is the control period; default
            :func:`closed_loop_ik`).
        lift_height: Swing apex (m).
    """
    from threadpoolctl import threadpool_limits

    sim = sim if sim is not None else closed_loop_params()
    if sim.controller != "wbid":
        raise ParameterError(
            f"the closed loop needs the balance controller: controller must be 'wbid', "
            f"got {sim.controller!r}"
        )
    p = params if params is not None else closed_loop_planner_params(scenario, planner)
    loop = ClosedLoop(
        scenario, sim, p, planner, solver, robot or load_robot(), ik_params, lift_height
    )
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        fall = loop.run(progress)
    return loop.result(fall, time.perf_counter() - t0)
