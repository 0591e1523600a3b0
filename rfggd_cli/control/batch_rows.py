r"""The rows of an expression system for a batch of states, compiled: rollouts and sensitivities.

A rollout asks :meth:`CBFCLFQP.step_data` for (G, h_G, f, g) at every step for a batch of B
states; the generic code is batch-first NumPy, dozens of array operations a step, and online
adaptation rolls out a batch of one to a few θ thousands of times, where NumPy's per-call
overhead, not arithmetic, is the cost. This module puts the generated function of one state
(:mod:`rfggd_cli.control.fast_rows`: the generic code's arithmetic operation by operation) in
a compiled loop over the batch,

    for b in 0 … B − 1:   rows(t, x_b, θ_b) → G_b (p, n_z), h_b (p,), f_b (n_x,), g_b (n_x, n_u)

with ε = θ_b[margin] per row where the margin is a parameter. It is the ``compiled`` hook of an
expression system's controller (:func:`rfggd_cli.scenarios.system.build`), in two variants,
each generated and compiled on its first call (numba's cache keeps the machine code beside the
generated module, :func:`rfggd_cli.control.fast_rows.load`):

* **real**: float64 arrays and a scalar time (rollouts). Equal to the generic code to the bit
  for rational expressions, to ~1e-15 relative where NumPy's vectorised sin, exp, … round
  differently from libm's.
* **complex**: complex128 arrays and a time per row (the complex step of the sensitivities,
  :mod:`rfggd_cli.complex_step`, stacks its tangent directions as rows). abs, sign, atan2,
  sign's derivatives and Heaviside in the complex-safe forms of
  :mod:`rfggd_cli.control.compiled`, and powers as NumPy's complex power (repeated
  multiplication for integer exponents: numba's exp-log power would leave a rounding error in
  the imaginary part far above the step h = 1e-30). The Jacobians equal the generic code's to
  ~1e-16 relative (not to the bit: NumPy's complex division and sums round differently).

Torch tensors, other dtypes, unbatched states and systems the generator does not cover
(constants given per sample, a hand-written part) get None, and the generic code serves
(``tests/control/test_batch_rows.py``: every shipped expression config on random states, times
and θ; rollouts and sensitivities against the generic ones).
"""

from __future__ import annotations

import ast
import re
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

# the complex variant (complex-step sensitivities): the complex-safe forms of abs, sign, atan2,
# sign's derivatives and Heaviside of rfggd_cli.control.compiled, written for numba, and a time
# per row (the complex step stacks its tangent directions as rows)
COMPLEX_CALLS = {"np.abs": "_cabs", "np.sign": "_csign", "np.arctan2": "_catan2",
                 "_zero": "_czero", "_heaviside": "_cheaviside"}  # fmt: skip
COMPLEX_HELPERS = """@njit(**JIT)
def _cabs(z):
    return z * np.sign((z + 0j).real)


@njit(**JIT)
def _csign(z):
    return np.sign((z + 0j).real)


@njit(**JIT)
def _catan2(y, x):
    yr, yi, xr, xi = (y + 0j).real, (y + 0j).imag, (x + 0j).real, (x + 0j).imag
    return np.arctan2(yr, xr) + 1j * (xr * yi - yr * xi) / (xr * xr + yr * yr)


@njit(**JIT)
def _cpow(a, b):
    a, b = a + 0j, b + 0j
    n = int(b.real) if b.imag == 0.0 and abs(b.real) < 100.0 else 0
    if b.imag != 0.0 or n != b.real or b.real == 0.0:
        return a**b
    if a.real == 0.0 and a.imag == 0.0:
        return a**b
    m = abs(n)
    r, p, mask = 1.0 + 0j, a, 1
    while True:
        if m & mask:
            r = r * p
        mask <<= 1
        if m < mask:
            break
        p = p * p
    return 1.0 / r if n < 0 else r


@njit(**JIT)
def _czero(z, *rest):
    return 0.0 * (z + 0j).real


@njit(**JIT)
def _cheaviside(z, *rest):
    return np.heaviside((z + 0j).real, 0.5)


"""
COMPLEX_BATCH = """

@njit(**JIT)
def rows_batch_complex(t, x, theta, consts, margin_index, margin, G, h, q, f, g):
    for b in range(x.shape[0]):
        eps = theta[b, margin_index] if margin_index >= 0 else margin
        rows(t[b], x[b], theta[b], consts, eps, G[b], h[b], q[b], f[b], g[b])
"""
DECORATOR = "@njit(**JIT)\n"


def complex_source(source: str) -> str:
    """The generated module of ``source`` (:func:`rfggd_cli.control.fast_rows.generate`) for
    complex arrays: the calls of ``rows`` mapped to the complex-safe helpers, and
    ``rows_batch_complex``, whose time is one entry per row."""
    head, sep, body = source.partition("def rows(")
    if not sep or not head.endswith(DECORATOR):
        raise Unsupported("a generated module without its rows function")
    for name, safe in COMPLEX_CALLS.items():
        body = re.sub(rf"(?<![\w.]){re.escape(name)}\(", f"{safe}(", body)
    tree = _PowersAsCalls().visit(ast.parse(sep + body))
    body = ast.unparse(tree).removeprefix(sep)
    return head[: -len(DECORATOR)] + COMPLEX_HELPERS + DECORATOR + sep + body + COMPLEX_BATCH


class _PowersAsCalls(ast.NodeTransformer):
    """a ** b → _cpow(a, b): NumPy's complex power (repeated multiplication for integer
    exponents below 100, as npymath's cpow), where numba's exp-log form would leave a rounding
    error in the imaginary part far above the complex step's h = 1e-30."""

    def visit_BinOp(self, node: ast.BinOp) -> ast.expr:
        self.generic_visit(node)
        if isinstance(node.op, ast.Pow):
            return ast.Call(ast.Name("_cpow", ast.Load()), [node.left, node.right], [])
        return node


CACHE_SIZE = 64  # controllers whose generated function is kept (a run uses one to a few)


class BatchRows:
    """The ``compiled`` hook of an expression system's controllers (module docstring):
    ``hook(ctrl, t, x, θ)`` → (G (B, p, n_z), h_G (B, p), f (B, n_x), g (B, n_x, n_u)) or
    None. One hook serves the controllers derived from one (``dataclasses.replace`` keeps it),
    each with its own generated function, kept per controller."""

    GENERATED = True  # generated from the controller's own expressions (fast_rows.generate)

    def __init__(self) -> None:
        self._kept: dict[tuple[int, str], tuple[Any, tuple | None]] = {}  # -> (ctrl, parts)
        self._lock = threading.Lock()

    def __call__(self, ctrl: Any, t: Any, x: Any, theta: Any) -> tuple | None:
        kind = _kind(t, x, theta)
        if kind is None:
            return None
        parts = self._parts(ctrl, kind)
        if parts is None:
            return None
        fn, consts, margin_index, margin = parts
        B, n_x, n_u, p, n_z = x.shape[0], x.shape[1], ctrl.n_u, ctrl.n_rows, ctrl.n_z
        if n_x != ctrl.dynamics.n_x or theta.shape[1] != len(ctrl.param_names):
            return None
        dtype = np.complex128 if kind == "complex" else np.float64
        if kind == "complex":  # a time per row, everything complex
            t = np.ascontiguousarray(np.broadcast_to(np.asarray(t, dtype=dtype), (B,)))
        else:
            t = float(t)
        G, h = np.empty((B, p, n_z), dtype), np.empty((B, p), dtype)
        f, g = np.empty((B, n_x), dtype), np.empty((B, n_x, n_u), dtype)
        fn(t, np.ascontiguousarray(x, dtype=dtype), np.ascontiguousarray(theta, dtype=dtype),
           consts, margin_index, margin, G, h, np.empty((B, n_z), dtype), f, g)  # fmt: skip
        return G, h, f, g

    def _parts(self, ctrl: Any, kind: str = "real") -> tuple | None:
        """(the compiled batch function of ``kind``, its constants, the margin's θ index or
        −1, the constant margin) of ``ctrl``, or None where the generator does not cover it."""
        key = (id(ctrl), kind)
        kept = self._kept.get(key)
        if kept is not None and kept[0] is ctrl:
            return kept[1]
        with self._lock:
            try:
                source, consts = generate(ctrl)
                if kind == "complex":
                    fn, _ = load(complex_source(source), "rows_batch_complex")
                else:
                    fn, _ = load(source + BATCH, "rows_batch")
            except Unsupported:
                parts = None
            else:
                idx = ctrl.param_names.index(ctrl.margin_param) if ctrl.margin_param else -1
                parts = (fn, consts, idx, float(ctrl.margin))
            if len(self._kept) >= CACHE_SIZE:
                self._kept.clear()
            self._kept[key] = (ctrl, parts)
        return parts


def _kind(t: Any, x: Any, theta: Any) -> str | None:
    """ "real" (float64 arrays, a scalar time: rollouts), "complex" (complex128 or float64
    arrays, at least one complex, a time per row or one: complex-step sensitivities), or None
    (anything else: torch tensors, other dtypes, unbatched states)."""
    arrays = (x, theta)
    if not all(type(a) is np.ndarray and a.ndim == 2 for a in arrays):
        return None
    if x.shape[0] != theta.shape[0]:
        return None
    dtypes = {x.dtype, theta.dtype}
    if dtypes == {np.dtype(np.float64)}:
        return "real" if isinstance(t, float) else None
    if not dtypes <= {np.dtype(np.float64), np.dtype(np.complex128)}:
        return None
    t = np.asarray(t)
    if t.dtype not in (np.float64, np.complex128) or t.shape not in ((), (x.shape[0],)):
        return None
    return "complex"


__all__ = ["BatchRows"]
