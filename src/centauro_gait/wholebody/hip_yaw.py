"""Distance of each wheel from its leg's hip-yaw axis: where CENTAURO's legs are singular
(issue 18 item 6, ``benchmarks/turn_slip_mechanism.py``).

The hip-yaw joints sit on the base (parent: the free flyer), so the frame X₀,j of leg j's hip yaw
at zero angle is the base placement times a constant joint placement, and the joint turns about a
constant axis a_j of it. Every joint below the hip yaw turns about an axis normal to the leg's
plane or along the shank, and the wheel's ground point lies :data:`LEG_PLANE_OFFSET` off that plane
(its coordinate along the pitch axes in the hip-yaw joint frame, the same in every configuration
of the leg: tests/wholebody/test_hip_yaw.py). With u = X₀,j⁻¹ p the ground point in X₀,j, its
distance from the axis and its coordinate in the leg's plane are

    r = ‖u − (a_j · u) a_j‖ ≥ o,    x = ±√(r² − o²).

r depends on the base's pose over the wheel only, not on the hip yaw (which turns the leg's plane
about the axis). At r = o (x = 0) the leg cannot move its wheel toward or away from the axis (a
singularity); there it can fold through its plane (x changes sign). The wheel stands about 0.73 m
below the hip, so a base tilt of 1° moves u by 13 mm.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import IKError

#: Distance (m) of the wheel's ground point from the plane of its leg through the hip-yaw axis
#: (all four legs; measured on the model by tests/wholebody/test_hip_yaw.py).
LEG_PLANE_OFFSET = 0.0974


class HipAxisGeometry:
    """r_j of the module doc for the four legs (report order).

    Args:
        robot: The loaded model (:class:`~centauro_gait.wholebody.robot.Robot`).
    """

    def __init__(self, robot) -> None:
        from ..legs import URDF_LEG

        m = robot.model
        self.joints = [m.getJointId(f"hip_yaw_{u}") for u in URDF_LEG]
        if any(m.parents[j] != 1 for j in self.joints):  # pragma: no cover - model check
            raise IKError("the hip-yaw joints must hang from the free-flyer base (joint 1)")
        self.placements = [m.jointPlacements[j] for j in self.joints]
        self.axes = np.array([m.joints[j].extract().axis for j in self.joints], dtype=float)
        self.axes /= np.linalg.norm(self.axes, axis=1)[:, None]

    def distances(self, base, points: np.ndarray) -> np.ndarray:
        """(4,) distances r_j (m) of ``points`` (4, 3, world) from the hip-yaw axes, for the
        base placement ``base`` (``pin.SE3``, Pinocchio's ``oMi[1]``)."""
        r = np.empty(4)
        for i, X in enumerate(self.placements):
            u = (base * X).actInv(np.asarray(points[i], dtype=float))
            r[i] = np.linalg.norm(u - (self.axes[i] @ u) * self.axes[i])
        return r
