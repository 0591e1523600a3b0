r"""The leader-follower's QP rows compiled: :meth:`CBFCLFQP.step_data` in one numba loop.

Online adaptation rolls the leader-follower out thousands of times over short horizons with a
batch of one to a few θ, where each step's cost is NumPy's per-call overhead (about 30 array
operations a step, each a microsecond or more on arrays of three rows), not arithmetic. This
kernel computes the same (G, h_G, f, g) of the module :mod:`rfggd_cli.control.cbf_clf_qp` for
the scenario's certificates (h₁, h₂ distance barriers, h₃ field of view, V distance Lyapunov;
formulas in :mod:`rfggd_cli.control.certificates`) and its unicycle-with-leader dynamics, per
batch row, with every floating-point operation in the order the NumPy code performs it, so its
results are equal to the bit (``tests/test_leader_follower_kernel.py`` checks it on random
states, every bound and margin variant, against the generic path).

It is used only for real float64 NumPy arrays (rollouts); complex arrays (complex-step
sensitivities) and torch tensors (the independent reverse-mode check) take the generic path,
as does a controller whose certificates are not the four above (``supports``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from rfggd_cli.control.certificates import DistanceBarrier, DistanceLyapunov, FieldOfViewBarrier
from rfggd_cli.control.dynamics import UnicycleWithLeader

KINDS = (DistanceBarrier, DistanceBarrier, FieldOfViewBarrier, DistanceLyapunov)
N_X, N_U, N_CERT = 5, 2, 4  # states, inputs, certificates (3 CBF rows + 1 CLF row)


def supports(ctrl: Any) -> bool:
    """Whether the kernel computes this controller's rows: the leader-follower's dynamics, its
    three barriers then one Lyapunov function, linear class-K functions."""
    certs = ctrl.certificates
    return (
        type(ctrl.dynamics) is UnicycleWithLeader
        and len(ctrl.barriers) == 3
        and len(ctrl.clfs) == 1
        and all(type(c) is k for c, k in zip(certs, KINDS, strict=True))
        and certs[0].kind == "max"
        and certs[1].kind == "min"
        and all(c.class_k == "linear" for c in certs)
    )


def step_data(ctrl: Any, t: float, x: np.ndarray, theta: np.ndarray) -> tuple | None:
    """(G (B, p, 3), h_G (B, p), f (B, 5), g (B, 5, 2)) of ``ctrl`` at the scalar time t, or
    None when the arrays are not real float64 NumPy arrays (the caller takes the generic
    path). x (B, 5), θ (B, n_θ)."""
    if not (
        type(x) is np.ndarray
        and x.dtype == np.float64
        and type(theta) is np.ndarray
        and theta.dtype == np.float64
        and isinstance(t, float)
    ):
        return None
    constants = _constants(ctrl)
    if constants is None:
        return None
    rates, margin_index, margins_on, geometry, rows = constants
    nb = rows.shape[0]
    B = x.shape[0]
    h_b = np.empty((B, nb))
    for r, b in enumerate(ctrl.bounds):
        h_b[:, r] = b.rhs(t, x)
    x = np.ascontiguousarray(x)
    theta = np.ascontiguousarray(theta)
    return _rows(t, x, theta, rates, margin_index, margins_on, geometry, rows, h_b)


_CACHE: dict[int, tuple[Any, tuple | None]] = {}  # id(ctrl) -> (ctrl, constants or None)
CACHE_SIZE = 64  # controllers whose constants are kept (a run uses one to a few)


def _constants(ctrl: Any) -> tuple | None:
    """The kernel's per-controller inputs (rate indices, the margin's θ index
    or −1, whether margins apply, the geometry vector, the bound rows), or None when the
    kernel does not support the controller; built once per controller (a frozen dataclass:
    its constants cannot change)."""
    hit = _CACHE.get(id(ctrl))
    if hit is not None and hit[0] is ctrl:
        return hit[1]
    if not supports(ctrl):
        _CACHE[id(ctrl)] = (ctrl, None)
        return None
    dyn = ctrl.dynamics
    h1, h2, h3, v = ctrl.certificates
    idx = {n: i for i, n in enumerate(ctrl.param_names)}
    rates = np.array([idx[c.param] for c in (h1, h2, h3, v)], dtype=np.int64)
    margin_index = idx[ctrl.margin_param] if ctrl.margin_param is not None else -1
    rows = ctrl.bound_matrix()
    geometry = np.array(
        [
            h1.s_min, h1.s_max, h2.s_min, h2.s_max,
            math.cos(math.radians(h3.fov_deg) / 2.0), v.s_d,
            dyn.leader_speed_x, dyn.leader_amplitude_y, dyn.leader_frequency, ctrl.margin,
        ]
    )  # fmt: skip
    margins_on = bool(ctrl.margin_param is not None or ctrl.margin)
    out = (rates, margin_index, margins_on, geometry, rows)
    if len(_CACHE) >= CACHE_SIZE:
        _CACHE.clear()
    _CACHE[id(ctrl)] = (ctrl, out)
    return out


@njit(cache=True, nogil=True)
def _dynamics(b, x, geo, vy, f, g):
    """Row b of f = (0, 0, 0, v_Lx, v_Ly) and g = [(cos ψ, sin ψ, 0, 0, 0), (0, 0, 1, 0, 0)];
    returns (cos ψ, sin ψ)."""
    psi = x[b, 2]
    cp = math.cos(psi)
    sp = math.sin(psi)
    f[b, 0] = 0.0
    f[b, 1] = 0.0
    f[b, 2] = 0.0
    f[b, 3] = geo[6]
    f[b, 4] = vy
    for i in range(N_X):
        g[b, i, 0] = 0.0
        g[b, i, 1] = 0.0
    g[b, 0, 0] = cp
    g[b, 1, 0] = sp
    g[b, 2, 1] = 1.0
    return cp, sp


@njit(cache=True, nogil=True)
def _certificates(b, x, cp, sp, geo, half, scale, vals, grads):
    """The four certificates' values and gradients at row b (module docstring)."""
    dx = x[b, 3] - x[b, 0]
    dy = x[b, 4] - x[b, 1]
    s2 = dx * dx + dy * dy
    s = math.sqrt(s2)
    # h1 (kind max) and h2 (kind min): normalised squared distance
    for j in range(2):
        s_min, s_max = geo[2 * j], geo[2 * j + 1]
        den = s_max**2 - s_min**2
        if j == 0:
            vals[j] = (s_max**2 - s2) / den
            k = 2.0 * -1.0 / den
        else:
            vals[j] = (s2 - s_min**2) / den
            k = 2.0 * 1.0 / den
        grads[j, 0] = -k * dx
        grads[j, 1] = -k * dy
        grads[j, 2] = 0.0
        grads[j, 3] = k * dx
        grads[j, 4] = k * dy
    # h3: field of view
    c = dx * cp + dy * sp
    vals[2] = (c / s - half) * scale
    s3 = s * s * s
    ddx = cp / s - c * dx / s3
    ddy = sp / s - c * dy / s3
    dpsi = (-dx * sp + dy * cp) / s
    grads[2, 0] = -ddx * scale
    grads[2, 1] = -ddy * scale
    grads[2, 2] = dpsi * scale
    grads[2, 3] = ddx * scale
    grads[2, 4] = ddy * scale
    # V: squared distance error
    e = s - geo[5]
    vals[3] = e * e
    kv = 2.0 * e / s
    grads[3, 0] = -kv * dx
    grads[3, 1] = -kv * dy
    grads[3, 2] = 0.0
    grads[3, 3] = kv * dx
    grads[3, 4] = kv * dy


@njit(cache=True, nogil=True)
def _certificate_rows(b, vals, grads, f, g, theta, rates, margin_index, margins_on, geo, G, h):
    """Rows 0 … 3 of G and h_G at row b: CBF rows −L_g h u ≤ L_f h + α h (− ε), the CLF row
    L_g V u − δ ≤ −L_f V − k V (:mod:`rfggd_cli.control.cbf_clf_qp`)."""
    for m in range(N_CERT):
        lf = 0.0
        for i in range(N_X):
            lf += grads[m, i] * f[b, i]
        lg0 = grads[m, 0] * g[b, 0, 0]
        lg1 = grads[m, 0] * g[b, 0, 1]
        for i in range(1, N_X):
            lg0 += grads[m, i] * g[b, i, 0]
            lg1 += grads[m, i] * g[b, i, 1]
        kappa = vals[m]  # linear class-K
        rate = theta[b, rates[m]]
        sign = -1.0 if m < 3 else 1.0
        G[b, m, 0] = lg0 * sign
        G[b, m, 1] = lg1 * sign
        G[b, m, 2] = -1.0 if m == 3 else 0.0
        hm = (0.0 + lf + rate * kappa) * (-sign)
        if margins_on:
            eps = theta[b, margin_index] if margin_index >= 0 else geo[9]
            hm = hm - eps * 1.0 if m < 3 else hm - eps * 0.0
        h[b, m] = hm


@njit(cache=True, nogil=True)
def _rows(t, x, theta, rates, margin_index, margins_on, geo, rows, h_b):
    """The kernel (module docstring); geo = (s_min₁, s_max₁, s_min₂, s_max₂, cos(φ/2), s_d,
    v_Lx, A, f_L, ε)."""
    B = x.shape[0]
    nb = rows.shape[0]
    p = N_CERT + nb
    G = np.empty((B, p, N_U + 1))
    h = np.empty((B, p))
    f = np.empty((B, N_X))
    g = np.empty((B, N_X, N_U))
    grads = np.empty((N_CERT, N_X))
    vals = np.empty(N_CERT)
    half = geo[4]
    scale = 1.0 / (1.0 - half)
    vy = geo[7] * math.sin(2.0 * math.pi * geo[8] * t)
    for b in range(B):
        cp, sp = _dynamics(b, x, geo, vy, f, g)
        _certificates(b, x, cp, sp, geo, half, scale, vals, grads)
        _certificate_rows(b, vals, grads, f, g, theta, rates, margin_index, margins_on, geo, G, h)
        for r in range(nb):
            for col in range(N_U + 1):
                G[b, N_CERT + r, col] = rows[r, col] + 0.0
            h[b, N_CERT + r] = h_b[b, r]
    return G, h, f, g


__all__ = ["step_data", "supports"]
