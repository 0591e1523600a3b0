r"""Differentiable batched QP/LP layer: ``solve_qp(P, q, G, h, A=None, b=None)`` (torch).

    z*(P, q, G, h, A, b) = argmin_z ½ zᵀPz + qᵀz   s.t.   G z ≤ h,   A z = b,
    P = Pᵀ ⪰ 0 (P = 0: an LP).

* Inputs: float tensors (or arrays), batched ``(B,n,n), (B,n), (B,p,n), (B,p), (B,m,n), (B,m)``
  or unbatched ``(n,n), (n,), (p,n), (p,), (m,n), (m,)``; an unbatched argument is broadcast
  against batched ones. Computation is float64 whatever comes in.
* h_i = +∞ is no constraint (the row is dropped for that problem), h_i = −∞ makes the problem
  infeasible, NaN (or ±∞ outside h) makes it ``failed``; nothing raises for data values
  (:mod:`rfggd_cli.qp.batch`).
* Output: :class:`QPSolution` with ``z`` (NaN unless optimal), ``lam`` (λ ≥ 0), ``nu`` (ν, free),
  ``feasible`` (bool per problem: the QP has a solution), ``status`` (``optimal``,
  ``infeasible``, ``unbounded``, ``failed``), ``detail`` (why, and who answered), ``backend``
  (``fast`` | ``clarabel`` | ``none``) and the ``active`` mask used for differentiation.
* ``backend="fast"`` (default): the compiled dense kernel, verified answers, Clarabel for what it
  cannot settle and above the size threshold; ``backend="clarabel"``: every problem through
  Clarabel (:mod:`rfggd_cli.qp.batch` documents the dispatch and every tolerance).
* Gradients: ``z`` is differentiable w.r.t. P, q, G, h, A, b by implicit differentiation of the
  KKT conditions at the solution (:mod:`rfggd_cli.qp.kkt`, with the equality multipliers ν),
  never by unrolling iterations. At a weakly active constraint (λ_i = 0 on the boundary) the
  constraint counts as inactive: the gradient is the one-sided derivative for perturbations that
  relax that constraint. At a degenerate LP vertex the basis that carries the multipliers
  defines the derivative (same one-sided convention). Problems without a solution contribute
  zero gradient; dropped rows (h_i = +∞) get zero gradient.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from rfggd_cli.qp import _vjp, batch, kkt
from rfggd_cli.qp.batch import BACKENDS, ArraySolution
from rfggd_cli.qp.batch import solve_arrays as solve_arrays  # the NumPy entry point, re-exported
from rfggd_cli.qp.status import labels

_F64 = torch.float64


@dataclass(slots=True)
class QPSolution:
    """Solution of a (batch of) QP(s); shapes without the batch axis for an unbatched call.

    z: primal, (B, n), NaN where not optimal; differentiable.
    lam: multipliers λ ≥ 0 of G z ≤ h, (B, p); nu: multipliers ν of A z = b, (B, m).
    feasible: bool (B,): a solution exists (status ``optimal``).
    active: bool (B, p): the active set A = {λ_i > τ} used by the derivative.
    status, detail, backend: per problem (numpy str arrays, or str when unbatched).
    result: the NumPy :class:`~rfggd_cli.qp.batch.ArraySolution` behind all of them (the
    tensors other than z share its memory).
    """

    z: torch.Tensor
    result: ArraySolution = field(repr=False)
    unbatched: bool = False

    def _t(self, a: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(a)
        return t[0] if self.unbatched else t

    def _one(self, a: np.ndarray):
        return str(a[0]) if self.unbatched else a

    @property
    def lam(self) -> torch.Tensor:
        return self._t(self.result.lam)

    @property
    def nu(self) -> torch.Tensor:
        return self._t(self.result.nu)

    @property
    def active(self) -> torch.Tensor:
        return self._t(self.result.active)

    @property
    def feasible(self) -> torch.Tensor:
        return self._t(self.result.codes == 0)

    @property
    def status(self) -> np.ndarray | str:
        """``optimal`` | ``infeasible`` | ``unbounded`` | ``failed`` per problem."""
        return self._one(labels(self.result.codes))

    @property
    def detail(self) -> np.ndarray | str:
        """Why each problem has its status, and which backend answered."""
        return self._one(self.result.detail)

    @property
    def backend(self) -> np.ndarray | str:
        """``fast`` | ``clarabel`` | ``none`` per problem."""
        return self._one(self.result.backend)


def _np(x: torch.Tensor, core: int, B: int) -> np.ndarray:
    """float64 C-contiguous writeable (B, …) view or copy of a tensor."""
    # numpy(force=True) detaches in one call (it shares memory with a CPU float64 tensor)
    a = x.numpy(force=True) if x.dtype == _F64 else x.detach().to(_F64).numpy(force=True)
    if a.ndim == core:
        a = a[None] if B == 1 else np.broadcast_to(a, (B, *a.shape))
    elif a.shape[0] != B:
        a = np.broadcast_to(a, (B, *a.shape[1:]))
    if not (a.flags.c_contiguous and a.flags.writeable):
        a = np.array(a, dtype=np.float64, order="C")
    return a


def _grad(g: np.ndarray, x: torch.Tensor, core: int) -> torch.Tensor:
    """Gradient of a (possibly broadcast) input from the batched gradient g."""
    if x.ndim == core:
        g = g.sum(axis=0) if g.shape[0] != 1 else g[0]
    elif x.shape[0] != g.shape[0]:
        g = g.sum(axis=0, keepdims=True)
    return torch.from_numpy(g)


class _QPFunction(torch.autograd.Function):
    """z*(P, q, G, h, A, b) with the KKT backward of :mod:`rfggd_cli.qp.kkt`."""

    @staticmethod
    def forward(ctx, cfg, P, q, G, h, A=None, b=None):
        B, backend, out, unbatched = cfg
        Pn, qn, Gn, hn = _np(P, 2, B), _np(q, 1, B), _np(G, 2, B), _np(h, 1, B)
        if A is None:
            An, bn = batch.no_equalities(B, qn.shape[1])
        else:
            An, bn = _np(A, 2, B), _np(b, 1, B)
        sol = batch.solve_batch(Pn, qn, Gn, hn, An, bn, backend=backend)
        out.append(sol)
        ctx.saved = (Pn, Gn, An, sol, P, q, G, h, A, b)
        return torch.from_numpy(sol.z[0] if unbatched else sol.z)

    @staticmethod
    def backward(ctx, gz):
        Pn, Gn, An, sol, P, q, G, h, A, b = ctx.saved
        v = gz.numpy(force=True)
        if v.ndim == 1:
            v = v[None]
        if not v.flags.c_contiguous:
            v = np.ascontiguousarray(v)
        z, lam, nu, act = sol.z, sol.lam, sol.nu, sol.active
        dP, dq, dG, dh, dA, db, singular, nsing = _vjp.vjp_batch(Pn, Gn, An, z, lam, nu, act, v)
        if nsing:  # least-squares (minimum-norm) derivative, see qp.kkt
            s = np.flatnonzero(singular)
            ls = kkt.vjp(Pn[s], Gn[s], z[s], lam[s], act[s], v[s], An[s], nu[s])
            for full, part in zip((dP, dq, dG, dh, dA, db), ls, strict=True):
                full[s] = part
        nf = ctx.needs_input_grad
        grads = (
            None,
            _grad(dP, P, 2) if nf[1] else None,
            _grad(dq, q, 1) if nf[2] else None,
            _grad(dG, G, 2) if nf[3] else None,
            _grad(dh, h, 1) if nf[4] else None,
        )
        if A is None:
            return grads
        return (
            *grads,
            _grad(dA, A, 2) if nf[5] else None,
            _grad(db, b, 1) if nf[6] else None,
        )


def _tensor(x, name: str) -> torch.Tensor:
    if not isinstance(x, torch.Tensor):
        x = torch.as_tensor(np.asarray(x, dtype=np.float64))
    if not torch.is_floating_point(x):
        raise TypeError(f"{name}: expected a floating-point tensor, got dtype {x.dtype}")
    return x


def _batch_size(args, cores) -> int:
    B = 1
    for name, x, core in zip(("P", "q", "G", "h", "A", "b"), args, cores, strict=True):
        if x is None:
            continue
        if x.ndim == core + 1:
            if B != 1 and x.shape[0] not in (1, B):
                raise ValueError(f"{name}: batch size {x.shape[0]} does not match batch size {B}")
            B = max(B, x.shape[0])
        elif x.ndim != core:
            raise ValueError(f"{name}: expected {core} or {core + 1} dimensions, got {x.ndim}")
    return B


def solve_qp(
    P: torch.Tensor,
    q: torch.Tensor,
    G: torch.Tensor,
    h: torch.Tensor,
    A: torch.Tensor | None = None,
    b: torch.Tensor | None = None,
    *,
    backend: str = "fast",
) -> QPSolution:
    """Solve min ½zᵀPz + qᵀz s.t. Gz ≤ h, Az = b, batched, differentiably (module docstring).

    P: (B, n, n) or (n, n); q: (B, n) or (n,); G: (B, p, n) or (p, n); h: (B, p) or (p,);
    A: (B, m, n) or (m, n) and b: (B, m) or (m,), both or neither.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if (A is None) != (b is None):
        raise ValueError("A and b: expected both or neither, got only one of them")
    P, q, G, h = _tensor(P, "P"), _tensor(q, "q"), _tensor(G, "G"), _tensor(h, "h")
    if A is not None:
        A, b = _tensor(A, "A"), _tensor(b, "b")
    n, p = q.shape[-1], h.shape[-1]
    if P.shape[-2:] != (n, n):
        raise ValueError(f"P: expected shape (..., {n}, {n}) to match q, got {tuple(P.shape)}")
    if G.shape[-2:] != (p, n):
        raise ValueError(
            f"G: expected shape (..., {p}, {n}) to match h and q, got {tuple(G.shape)}"
        )
    if A is not None and A.shape[-2:] != (b.shape[-1], n):
        raise ValueError(
            f"A: expected shape (..., {b.shape[-1]}, {n}) to match b and q, got {tuple(A.shape)}"
        )
    unbatched = q.ndim == 1 and h.ndim == 1 and P.ndim == 2 and G.ndim == 2
    if A is not None:
        unbatched = unbatched and A.ndim == 2 and b.ndim == 1
    B = 1 if unbatched else _batch_size((P, q, G, h, A, b), (2, 1, 2, 1, 2, 1))
    out: list[ArraySolution] = []
    cfg = (B, backend, out, unbatched)
    if A is None:
        z = _QPFunction.apply(cfg, P, q, G, h)
    else:
        z = _QPFunction.apply(cfg, P, q, G, h, A, b)
    return QPSolution(z, out[0], unbatched)
