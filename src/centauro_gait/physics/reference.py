"""Reference of the whole-body inverse-dynamics controller (:mod:`.balance`): the planned
motion and its derivatives at every sample (:func:`reference_from_plan`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class WbidReference:
    """1 kHz reference of the controller (N samples), derived from the IK's plan.

    Attributes:
        com, dcom, ddcom: (N, 3) CoM position, velocity, acceleration.
        feet, dfeet, ddfeet: (N, 4, 3) wheel ground points (swing tracking).
        rot: (N, 3, 3) base orientation; omega, domega: (N, 3) its angular velocity and
            acceleration (world frame).
        qj, vj, aj: (N, nv − 6) joint positions (Pinocchio velocity order), velocities,
            accelerations.
    """

    com: np.ndarray
    dcom: np.ndarray
    ddcom: np.ndarray
    feet: np.ndarray
    dfeet: np.ndarray
    ddfeet: np.ndarray
    rot: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    qj: np.ndarray
    vj: np.ndarray
    aj: np.ndarray


def reference_from_plan(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    com: np.ndarray,
    feet: np.ndarray,
    z_offset: float = 0.0,
) -> WbidReference:
    """Derivatives of the plan by finite differences (δt = t₁ − t₀).

    v_i of ``joints.npz`` is the secant velocity from q_i to q_{i+1}, so the velocity at t_i
    is v̄_i = (v_{i−1} + v_i)/2 and the acceleration (v_i − v_{i−1})/δt (as the PD
    feed-forward). CoM and wheel references use central differences. ``z_offset`` shifts the
    heights (the simulation lowers the robot onto the floor at the start).
    """
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    vprev = np.vstack([v[:1], v[:-1]])
    vbar = 0.5 * (vprev + v)
    acc = (v - vprev) / dt
    dz = np.array([0.0, 0.0, z_offset])
    c = com + dz
    f = feet + dz
    grad = (lambda x: np.gradient(x, dt, axis=0)) if len(t) > 2 else (lambda x: np.zeros_like(x))
    rot = _rotations(q[:, 3:7])
    omega = np.einsum("nij,nj->ni", rot, vbar[:, 3:6])
    return WbidReference(
        com=c,
        dcom=grad(c),
        ddcom=grad(grad(c)),
        feet=f,
        dfeet=grad(f),
        ddfeet=grad(grad(f)),
        rot=rot,
        omega=omega,
        domega=grad(omega),
        qj=q[:, 7:].copy(),
        vj=vbar[:, 6:].copy(),
        aj=acc[:, 6:].copy(),
    )


def _rotations(qxyzw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 4) quaternions (x, y, z, w), normalised first."""
    import pinocchio as pin

    q = qxyzw / np.linalg.norm(qxyzw, axis=-1, keepdims=True)
    return np.array([pin.Quaternion(qi).toRotationMatrix() for qi in q]).reshape(len(q), 3, 3)
