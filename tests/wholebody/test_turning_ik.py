"""The IK of turning walks (issue 18): the base follows the planned heading, stance feet stay.

Walks made by the MPC (turns in place at 0.1 and 0.2 rad/s and a 1 m circle at 0.1 m/s), written
and transferred by ``run_ik_on_dir``; checked on the written files only: the base yaw from the
free-flyer quaternion of ``joints.npz`` (scipy) against ``trajectory.npz`` ``yaw`` interpolated
at the joint times, the contact points from Pinocchio's forward kinematics on ``joints.npz`` q,
the distances between the legs' collision meshes from Pinocchio's geometry model (coal) on the
same q.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from scipy.spatial.transform import Rotation  # noqa: E402

from centauro_gait.legs import URDF_LEG  # noqa: E402
from centauro_gait.runs.summary import RunSummary, write_summary  # noqa: E402
from centauro_gait.runs.trajectory import read_trajectory, write_trajectory  # noqa: E402
from centauro_gait.scenario import Scenario, Segment  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402
from centauro_gait.wholebody.pipeline import run_ik_on_dir  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402

#: Base yaw tracking bound (rad): the heading task is a level-2 task (it yields to the CoM and
#: the feet); measured 0.012 rad on the turn in place (docs/ik.md).
YAW_TOL = 0.02
#: A stance contact point may move by this much (m) over its stance (as for straight walks).
SLIP_TOL = 1e-3
#: Smallest distance (m) between the collision meshes of adjacent legs (the 4 cm margin of the
#: knee clearance, docs/ik.md).
MESH_GAP = 0.04

WALKS = {
    "turn-in-place": (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.0, 0.0), 0.1)),
    # the front knees' clearance binding against the feet turned the whole body here
    # (40000 rad/s² at 4.8 s with a 0.20 m front clearance)
    "turn-in-place-0.2": (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.0, 0.0), 0.2)),
    "circle": (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0), 0.1)),
}


@pytest.fixture(scope="module", params=sorted(WALKS))
def turned(request, tmp_path_factory):
    """(trajectory, joints.npz arrays) of a 7 s turning walk transferred at 1 kHz."""
    sc = Scenario(request.param, 7.0, WALKS[request.param], (), {})
    traj = run_scenario(sc)
    d = tmp_path_factory.mktemp(request.param)
    write_trajectory(d, traj)
    write_summary(d, RunSummary(params=sc.make_params().to_dict()))
    run_ik_on_dir(d, progress=False)
    with np.load(d / "joints.npz") as data:
        joints = {k: data[k] for k in data.files}
    return read_trajectory(d), joints


def _base_yaw(q: np.ndarray) -> np.ndarray:
    """Unwrapped base yaw (rad) of the free-flyer quaternions q[:, 3:7] (x, y, z, w)."""
    R = Rotation.from_quat(q[:, 3:7]).as_matrix()
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def test_base_yaw_follows_the_planned_heading(turned):
    traj, J = turned
    ref = np.interp(J["t"], traj.t, traj.yaw)
    yaw = _base_yaw(J["q"])
    err = np.abs(yaw - ref)
    print(f"\nheading {ref[-1]:.3f} rad at the end; base yaw error max {err.max():.4f} rad")
    assert ref[-1] > 0.3  # the walk turned (0.1 rad/s once the gait walks)
    assert err.max() <= YAW_TOL


def test_stance_feet_do_not_slide_while_turning(turned):
    traj, J = turned
    robot = load_robot()
    m = robot.model
    d = m.createData()
    frames = [m.getFrameId(f"contact_{u}") for u in URDF_LEG]
    step = 2
    feet = []
    for qi in J["q"][::step]:
        pin.framesForwardKinematics(m, d, qi)
        feet.append([d.oMf[f].translation.copy() for f in frames])
    feet, stance = np.array(feet), J["stance"][::step]
    worst = 0.0
    for leg in range(4):
        start = None
        for i in range(len(stance)):
            if not stance[i, leg]:
                start = None
                continue
            start = i if start is None else start
            worst = max(worst, float(np.linalg.norm(feet[i, leg] - feet[start, leg])))
    print(f"\nlargest stance contact-point motion {worst * 1e3:.3f} mm")
    assert worst <= SLIP_TOL
    # and the feet went round with the heading: the last footholds turned with it
    psi = traj.yaw[-1]
    c, s = np.cos(psi), np.sin(psi)
    body = (traj.feet[-1] - traj.com[-1]) @ np.array([[c, -s], [s, c]])  # R(ψ)ᵀ (p - c)
    assert np.all(body[[0, 3], 1] > 0) and np.all(body[[1, 2], 1] < 0)  # left / right
    assert np.all(body[[0, 1], 0] > 0) and np.all(body[[2, 3], 0] < 0)  # front / rear


def test_feet_references_continuous_when_a_swing_lands_at_the_end(turned):
    """A file cut just before a touchdown (the swing lands at the file's end): the contact-point
    references stay continuous up to the last sample (they jumped back to the lift-off point)."""
    from centauro_gait.planning.params import Params
    from centauro_gait.runs.trajectory import ExecutedTrajectory
    from centauro_gait.wholebody.references import build_references

    traj, _ = turned
    st = traj.stance
    k = int(np.flatnonzero(~st[:-1].all(axis=1) & (st[1:].sum(axis=1) > st[:-1].sum(axis=1)))[0])
    arrays = {
        n: (a[: k + 1] if isinstance(a, np.ndarray) and a.shape[:1] == (traj.n_knots,) else a)
        for n, a in traj.arrays().items()
    }
    cut = ExecutedTrajectory(**arrays, dt=traj.dt)
    p = Params()
    refs = build_references(cut, p.h, p.swing_time)
    jump = np.abs(np.diff(refs.feet, axis=0)).max()
    assert jump <= 2e-3, jump  # a swing moves < 1.3 mm per ms; the old jump was ~0.3 m


def test_joint_accelerations_bounded_while_turning(turned):
    """The written joint velocities change by at most JOINT_ACC_BOUND δt per step over the whole
    turning walk, its end included (the file ends while the body turns)."""
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    _, J = turned
    dt = float(J["t"][1] - J["t"][0])
    acc = np.abs(np.diff(J["v"][:, 6:], axis=0)) / dt
    print(f"\nmax |q̈| {acc.max():.0f} rad/s² (bound {JOINT_ACC_BOUND:g})")
    assert acc.max() <= JOINT_ACC_BOUND


def _convex_twin(gm):
    """The geometry model with every mesh replaced by its convex hull (coal; primitives kept),
    the same pairs. A hull contains its mesh, so a hull distance is a lower bound of the mesh
    distance."""
    cm = pin.GeometryModel()
    for go in gm.geometryObjects:
        geo = go.geometry
        if hasattr(geo, "buildConvexRepresentation"):  # a mesh (BVH model)
            geo.buildConvexRepresentation(False)
            geo = geo.convex
        cm.addGeometryObject(
            pin.GeometryObject(go.name, go.parentJoint, go.parentFrame, go.placement, geo)
        )
    for pair in gm.collisionPairs:
        cm.addCollisionPair(pair)
    return cm


def _smallest_mesh_distance(m, gm, qs) -> float:
    """Smallest distance (m) between the meshes of ``gm``'s pairs over the configurations ``qs``.
    Exact (the mesh distances of coal decide it), pruned by the hull bound: at each q the pairs
    are visited by increasing hull distance, and those whose bound is not below the smallest mesh
    distance found so far cannot change it (a mesh pair costs ~2 ms, a hull pair ~4 µs)."""
    cm = _convex_twin(gm)
    d, gd, cd = m.createData(), pin.GeometryData(gm), pin.GeometryData(cm)
    worst = np.inf
    for qi in qs:
        pin.computeDistances(m, d, cm, cd, qi)
        bound = np.array([r.min_distance for r in cd.distanceResults])
        pin.updateGeometryPlacements(m, d, gm, gd, qi)
        for k in np.argsort(bound):
            if bound[k] >= worst:
                break
            worst = min(worst, pin.computeDistance(gm, gd, int(k)).min_distance)
    return worst


def test_leg_meshes_stay_apart_while_turning(turned):
    """Every pair of adjacent legs (hip pitch, knee and ankle links, their URDF collision meshes)
    stays at least MESH_GAP apart on the written q: the knee clearances of the IK are what
    keeps them so, the meshes are the independent reference."""
    _, J = turned
    robot = load_robot()
    m = robot.model
    gm = pin.buildGeomFromUrdf(
        m, str(robot.urdf_path), pin.COLLISION, package_dirs=[str(robot.urdf_path.parents[4])]
    )
    names = [g.name for g in gm.geometryObjects]
    links = ("hip2", "knee", "ankle1", "ankle2")
    for a, b in ((0, 1), (3, 2), (0, 3), (1, 2)):  # FL-FR, RL-RR, FL-RL, FR-RR (report order)
        for la in links:
            for lb in links:
                ga = names.index(f"{la}_{URDF_LEG[a]}_0")
                gb = names.index(f"{lb}_{URDF_LEG[b]}_0")
                gm.addCollisionPair(pin.CollisionPair(ga, gb))
    worst = _smallest_mesh_distance(m, gm, J["q"][::10])
    print(f"\nsmallest distance between adjacent legs' meshes {worst * 1e3:.1f} mm")
    assert worst >= MESH_GAP
