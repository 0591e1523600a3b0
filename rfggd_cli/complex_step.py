r"""Batched complex-step Jacobians of the NumPy model functions.

For a real-analytic f, f(x + i h v) = f(x) + i h f'(x) v + O(h²) with no subtractive
cancellation, so ∂f/∂x · v = Im f(x + i h v) / h is exact to rounding for tiny h (h = 1e-30 here).
All tangent directions of all K evaluation points are stacked into one batch of K·m complex points,
so the Jacobians of a whole rollout cost one vectorised NumPy evaluation per function.
Model code must therefore stay analytic (no abs, comparisons or max on inputs that carry
tangents); every function in :mod:`rfggd_cli.control` is, and ``tests/test_sensitivity.py``
checks the result against central differences and against reverse-mode autograd.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

H = 1e-30


def jacobians(
    fn: Callable[..., Any], args: Sequence[np.ndarray], argnums: Sequence[int]
) -> list[np.ndarray]:
    """Jacobians of every output of ``fn`` w.r.t. the arguments ``argnums``, stacked.

    args: arrays with a leading batch axis K; differentiated ones have shape (K, n_a). fn maps
    batched args to an output or a tuple of outputs with leading axis K. Returns, per output of
    shape (K, *s), an array (K, *s, m) with m = Σ n_a (columns in ``argnums`` order).
    """
    K = args[0].shape[0] if np.ndim(args[0]) else args[1].shape[0]
    sizes = [args[a].shape[1] for a in argnums]
    m = sum(sizes)
    batched = []
    for i, a in enumerate(args):
        a = np.asarray(a)
        rep = np.repeat(a[:, None], m, axis=1).astype(complex)  # (K, m, ...)
        if i in argnums:
            off = sum(sizes[: list(argnums).index(i)])
            n_a = a.shape[1]
            rep[:, off + np.arange(n_a), np.arange(n_a)] += 1j * H
        batched.append(rep.reshape(K * m, *a.shape[1:]))
    out = fn(*batched)
    outs = out if isinstance(out, tuple) else (out,)
    res = []
    for o in outs:
        o = np.asarray(o)
        d = (o.imag / H).reshape(K, m, *o.shape[1:])
        res.append(np.moveaxis(d, 1, -1))
    return res
