"""Reference QPs with closed-form solutions and derivatives (the one place for exact answers).

Each problem: min ½zᵀPz + qᵀz s.t. Gz ≤ h, with z*, and the Jacobians dz*/dq (n×n) and
dz*/dh (n×p) derived by hand in the docstrings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RefQP:
    name: str
    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    z: np.ndarray | None  # None when infeasible
    dz_dq: np.ndarray | None
    dz_dh: np.ndarray | None
    slacks: np.ndarray | None = None  # minimum-slack relaxation (infeasible problems)


def inactive_constraint() -> RefQP:
    """P = diag(2, 4), q = (−2, −4): z = −P⁻¹q = (1, 1); z₀ + z₁ ≤ 10 is slack.

    dz/dq = −P⁻¹ = −diag(½, ¼); dz/dh = 0.
    """
    P = np.diag([2.0, 4.0])
    return RefQP(
        "inactive",
        P,
        np.array([-2.0, -4.0]),
        np.array([[1.0, 1.0]]),
        np.array([10.0]),
        np.array([1.0, 1.0]),
        -np.linalg.inv(P),
        np.zeros((2, 1)),
    )


def one_active() -> RefQP:
    """P = I, q = (−2, −2), gᵀz ≤ 1 with g = (1, 1): z = (½, ½), λ = 3/2.

    Stationarity z = −q − gλ and gᵀz = h give λ = (−gᵀq − h)/gᵀg, so
    z = −(I − ggᵀ/2) q + g h / 2:  dz/dq = −(I − ggᵀ/2), dz/dh = g/2.
    """
    g = np.array([1.0, 1.0])
    return RefQP(
        "one_active",
        np.eye(2),
        np.array([-2.0, -2.0]),
        g[None, :],
        np.array([1.0]),
        np.array([0.5, 0.5]),
        -(np.eye(2) - np.outer(g, g) / 2),
        (g / 2)[:, None],
    )


def two_active() -> RefQP:
    """P = I, q = (−3, −3), z ≤ (1, 1): both active, z = h, λ = (2, 2); dz/dq = 0, dz/dh = I."""
    return RefQP(
        "two_active",
        np.eye(2),
        np.array([-3.0, -3.0]),
        np.eye(2),
        np.array([1.0, 1.0]),
        np.array([1.0, 1.0]),
        np.zeros((2, 2)),
        np.eye(2),
    )


def lp_vertex() -> RefQP:
    """LP min −z₀ − z₁ s.t. z₀ ≤ 1, z₁ ≤ 2, z ≥ 0: vertex z = (1, 2) = (h₀, h₁).

    dz/dq = 0 (the vertex does not move with a small change of cost); dz/dh = [I, 0].
    """
    return RefQP(
        "lp_vertex",
        np.zeros((2, 2)),
        np.array([-1.0, -1.0]),
        np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
        np.array([1.0, 2.0, 0.0, 0.0]),
        np.array([1.0, 2.0]),
        np.zeros((2, 2)),
        np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]),
    )


def infeasible_pair() -> RefQP:
    """z ≤ 0 and −z ≤ −1 (z ≥ 1): empty. Minimum slack: s₁ + s₂ = 1, minimised at s = (½, ½)."""
    return RefQP(
        "infeasible_pair",
        np.array([[1.0]]),
        np.array([0.0]),
        np.array([[1.0], [-1.0]]),
        np.array([0.0, -1.0]),
        None,
        None,
        None,
        slacks=np.array([0.5, 0.5]),
    )


def weakly_active() -> RefQP:
    """P = I, q = (−1, 0), z₀ ≤ 1: the unconstrained minimiser (1, 0) sits on the boundary, λ = 0.

    z₀(h) = min(h, 1): the derivative is 1 for h < 1 and 0 for h > 1. rfggd's convention (the
    constraint counts as inactive) gives the right-hand derivative dz/dh = 0, dz/dq = −I.
    """
    return RefQP(
        "weakly_active",
        np.eye(2),
        np.array([-1.0, 0.0]),
        np.array([[1.0, 0.0]]),
        np.array([1.0]),
        np.array([1.0, 0.0]),
        -np.eye(2),
        np.zeros((2, 1)),
    )


FEASIBLE = (inactive_constraint, one_active, two_active, lp_vertex, weakly_active)
ALL = (*FEASIBLE, infeasible_pair)
