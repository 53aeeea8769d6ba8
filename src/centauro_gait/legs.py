"""Leg labels: the one mapping table between the report and the robot model.

The report (footnote 2 of D2.6) labels legs clockwise from the front-left:
1 FL, 2 FR, 3 RR, 4 RL. The ``centauro_description`` URDF numbers its contact
frames 1 front-left, 2 front-right, **3 rear-left, 4 rear-right**. Everything in
this library (arrays of shape (..., 4, ...)) uses the report's order, with
index 0..3 standing for legs 1..4. Only the robot-model code converts, through
:data:`URDF_LEG`.
"""

from __future__ import annotations

#: Report leg names in array order (index 0 is report leg 1).
LEG_NAMES: tuple[str, str, str, str] = ("FL", "FR", "RR", "RL")

#: Report leg number (1-based) in array order.
REPORT_LEG: tuple[int, int, int, int] = (1, 2, 3, 4)

#: URDF leg number (suffix of ``contact_i``, ``j_wheel_i``...) for each array index.
URDF_LEG: tuple[int, int, int, int] = (1, 2, 4, 3)

#: Sign of the nominal x (front +1 / rear -1) and y (left +1 / right -1) offsets.
LEG_SIGN_X: tuple[int, int, int, int] = (1, 1, -1, -1)
LEG_SIGN_Y: tuple[int, int, int, int] = (1, -1, -1, 1)

#: The leg diagonally opposite each leg (FL-RR, FR-RL), as array indices.
DIAGONAL: tuple[int, int, int, int] = (2, 3, 0, 1)

#: Partitions of eq. (14)-(21), as array indices (I_A, I_B), Section 3.4.
PARTITIONS: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "front-back": ((0, 1), (2, 3)),  # I_A = {1, 2}, I_B = {3, 4}
    "left-right": ((0, 3), (1, 2)),  # I_A = {1, 4}, I_B = {2, 3}
}

#: Footspan pairs of eq. (26) and Table 1, as (i, j) array indices: bound on p_i - p_j.
#: (1,2) and (4,3): left minus right; (2,3) and (1,4): front minus rear.
FOOTSPAN_PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (3, 2), (1, 2), (0, 3))
