"""Initial-state consistency (22): α x_A0 + (1 - α) x_B0 = x_0, the measured CoM state."""

from __future__ import annotations

import numpy as np

from ..params import Params
from .layout import Layout


def consistency(params: Params, lay: Layout, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A (6, n), b (6,)) of (22): A v = b."""
    A = np.zeros((6, lay.n))
    A[:, lay.xA0] = params.alpha * np.eye(6)
    A[:, lay.xB0] = (1 - params.alpha) * np.eye(6)
    return A, np.asarray(x0, dtype=float).copy()
