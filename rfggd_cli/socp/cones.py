r"""The cone of a second-order-cone program: K = R₊^{m₀} × Q^{k₁} × … × Q^{k_N}.

Q^k = {(t, w) ∈ R × R^{k−1} : ‖w‖₂ ≤ t} is the second-order (Lorentz) cone; K is self-dual, so
the dual variable y of a row block lives in the same cone as its slack s. The Jordan product
of two vectors of one block is elementwise on R₊ and, on Q^k,

    x ∘ y = (xᵀy, x₀ ȳ + y₀ x̄) = Arw(x) y,     Arw(x) = [[x₀, x̄ᵀ], [x̄, x₀ I]]   (k, k),

so complementarity s ∘ y = 0 is bilinear and its differential is Arw(s) dy + Arw(y) ds = 0,
the row block of the conic KKT system that :mod:`rfggd_cli.socp.derivative` solves.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np


@dataclass(frozen=True)
class ConeDims:
    """``nonneg`` rows of R₊ first, then one second-order cone per entry of ``soc`` (its size
    k ≥ 2: the bound t and k − 1 entries of w), in Clarabel's order."""

    nonneg: int
    soc: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.nonneg < 0 or any(k < 2 for k in self.soc):
            raise ValueError(f"cone sizes must be nonneg >= 0 and soc >= 2, got {self}")

    @property
    def size(self) -> int:
        """m, the number of rows of A and b."""
        return self.nonneg + sum(self.soc)

    def soc_blocks(self) -> list[slice]:
        """The rows of each second-order cone, in order."""
        out, start = [], self.nonneg
        for k in self.soc:
            out.append(slice(start, start + k))
            start += k
        return out

    def clarabel(self) -> list[object]:
        """The cone list Clarabel takes (empty blocks left out)."""
        cones: list[object] = [clarabel.NonnegativeConeT(self.nonneg)] if self.nonneg else []
        return cones + [clarabel.SecondOrderConeT(k) for k in self.soc]


def arrow(x: np.ndarray, dims: ConeDims) -> np.ndarray:
    """Block-diagonal Arw(x) (m, m): diag(x) on the R₊ rows, [[x₀, x̄ᵀ], [x̄, x₀ I]] per cone."""
    m = dims.size
    out = np.zeros((m, m))
    idx = np.arange(dims.nonneg)
    out[idx, idx] = x[: dims.nonneg]
    for blk in dims.soc_blocks():
        xb = x[blk]
        a = blk.start
        k = blk.stop - a
        out[a : a + k, a : a + k] = np.eye(k) * xb[0]
        out[a, a : a + k] = xb
        out[a : a + k, a] = xb
    return out


def jordan(x: np.ndarray, y: np.ndarray, dims: ConeDims) -> np.ndarray:
    """x ∘ y (m,), block by block (the complementarity residual when x = s, y = y)."""
    return arrow(x, dims) @ y


def violation(x: np.ndarray, dims: ConeDims) -> float:
    """How far x (m,) is outside K: the largest of max(0, −x_j) on R₊ and max(0, ‖x̄‖ − x₀)
    per cone (0 inside K)."""
    worst = float(np.max(-x[: dims.nonneg], initial=0.0))
    for blk in dims.soc_blocks():
        xb = x[blk]
        worst = max(worst, float(np.linalg.norm(xb[1:]) - xb[0]))
    return max(worst, 0.0)
