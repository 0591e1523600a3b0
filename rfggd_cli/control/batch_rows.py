r"""The rows of an expression system for a batch of states, compiled: the rollouts' step data.

A rollout asks :meth:`CBFCLFQP.step_data` for (G, h_G, f, g) at every step for a batch of B
states; the generic code is batch-first NumPy, dozens of array operations a step, and online
adaptation rolls out a batch of one to a few θ thousands of times, where NumPy's per-call
overhead, not arithmetic, is the cost. This module puts the generated function of one state
(:mod:`rfggd_cli.control.fast_rows`: the generic code's arithmetic operation by operation) in
a compiled loop over the batch,

    for b in 0 … B − 1:   rows(t, x_b, θ_b) → G_b (p, n_z), h_b (p,), f_b (n_x,), g_b (n_x, n_u)

with ε = θ_b[margin] per row where the margin is a parameter. It is the ``compiled`` hook of an
expression system's controller (:func:`rfggd_cli.scenarios.system.build`): used only for real
float64 NumPy arrays and a scalar time (complex-step sensitivities and torch tensors take the
generic code), generated and compiled on the first call (numba's cache keeps the machine code
beside the generated module, :func:`rfggd_cli.control.fast_rows.load`), and never for a
system the generator does not cover (constants given per sample, a hand-written part): the
hook then returns None and the generic code serves. Its values equal the generic code's to
the bit for rational expressions and to ~1e-15 relative where NumPy's vectorised sin, exp, …
round differently from libm's (``tests/control/test_batch_rows.py``, every shipped expression
config on random states).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from rfggd_cli.control.fast_rows import Unsupported, generate, load

BATCH = """

@njit(**JIT)
def rows_batch(t, x, theta, consts, margin_index, margin, G, h, q, f, g):
    for b in range(x.shape[0]):
        eps = theta[b, margin_index] if margin_index >= 0 else margin
        rows(t, x[b], theta[b], consts, eps, G[b], h[b], q[b], f[b], g[b])
"""

CACHE_SIZE = 64  # controllers whose generated function is kept (a run uses one to a few)


class BatchRows:
    """The ``compiled`` hook of an expression system's controllers (module docstring):
    ``hook(ctrl, t, x, θ)`` → (G (B, p, n_z), h_G (B, p), f (B, n_x), g (B, n_x, n_u)) or
    None. One hook serves the controllers derived from one (``dataclasses.replace`` keeps it),
    each with its own generated function, kept per controller."""

    GENERATED = True  # generated from the controller's own expressions (fast_rows.generate)

    def __init__(self) -> None:
        self._kept: dict[int, tuple[Any, tuple | None]] = {}  # id(ctrl) -> (ctrl, parts)
        self._lock = threading.Lock()

    def __call__(self, ctrl: Any, t: Any, x: Any, theta: Any) -> tuple | None:
        if not (
            type(x) is np.ndarray and x.dtype == np.float64 and x.ndim == 2
            and type(theta) is np.ndarray and theta.dtype == np.float64 and theta.ndim == 2
            and isinstance(t, float) and x.shape[0] == theta.shape[0]
        ):  # fmt: skip
            return None
        parts = self._parts(ctrl)
        if parts is None:
            return None
        fn, consts, margin_index, margin = parts
        B, n_x, n_u, p, n_z = x.shape[0], x.shape[1], ctrl.n_u, ctrl.n_rows, ctrl.n_z
        if n_x != ctrl.dynamics.n_x or theta.shape[1] != len(ctrl.param_names):
            return None
        G, h = np.empty((B, p, n_z)), np.empty((B, p))
        f, g = np.empty((B, n_x)), np.empty((B, n_x, n_u))
        fn(float(t), np.ascontiguousarray(x), np.ascontiguousarray(theta), consts,
           margin_index, margin, G, h, np.empty((B, n_z)), f, g)  # fmt: skip
        return G, h, f, g

    def _parts(self, ctrl: Any) -> tuple | None:
        """(the compiled batch function, its constants, the margin's θ index or −1, the
        constant margin) of ``ctrl``, or None where the generator does not cover it."""
        key = id(ctrl)
        kept = self._kept.get(key)
        if kept is not None and kept[0] is ctrl:
            return kept[1]
        with self._lock:
            try:
                source, consts = generate(ctrl)
            except Unsupported:
                parts = None
            else:
                fn, _ = load(source + BATCH, "rows_batch")
                idx = ctrl.param_names.index(ctrl.margin_param) if ctrl.margin_param else -1
                parts = (fn, consts, idx, float(ctrl.margin))
            if len(self._kept) >= CACHE_SIZE:
                self._kept.clear()
            self._kept[key] = (ctrl, parts)
        return parts


__all__ = ["BatchRows"]
