"""Minimum-slack diagnosis of infeasible constraint sets (paper Case 2)."""

from __future__ import annotations

import numpy as np
import torch

from rfggd_cli.qp import diagnose_infeasibility, limiting_constraints
from tests import reference

T = torch.float64


def test_infeasible_pair_slacks_closed_form():
    r = reference.infeasible_pair()
    d = diagnose_infeasibility(torch.tensor(r.G, dtype=T), torch.tensor(r.h, dtype=T))
    np.testing.assert_allclose(d.slacks.numpy(), r.slacks, atol=1e-10)
    assert d.limiting.tolist() == [True, True]


def test_batched_diagnosis_singles_out_the_limiting_constraint():
    # 1) z ≤ 0, z ≥ 1 (both limiting); 2) feasible; 3) z ≤ 0, z ≥ 2, z ≤ 5 (the third is not)
    G = torch.tensor(
        [[[1.0], [-1.0], [0.0]], [[1.0], [-1.0], [0.0]], [[1.0], [-1.0], [1.0]]], dtype=T
    )
    h = torch.tensor([[0.0, -1.0, 1.0], [1.0, 0.0, 1.0], [0.0, -2.0, 5.0]], dtype=T)
    d = diagnose_infeasibility(G, h)
    np.testing.assert_allclose(
        d.slacks.numpy(), [[0.5, 0.5, 0], [0, 0, 0], [1.0, 1.0, 0]], atol=1e-10
    )
    idx = limiting_constraints(G, h)
    assert [list(i) for i in idx] == [[0, 1], [], [0, 1]]


def test_weighted_slacks_match_clarabel_reference():
    rng = np.random.default_rng(4)
    G = torch.tensor(rng.normal(size=(20, 6, 2)), dtype=T)
    h = torch.tensor(rng.normal(size=(20, 6)) - 1.0, dtype=T)
    fast = diagnose_infeasibility(G, h)
    ref = diagnose_infeasibility(G, h, backend="clarabel")
    # The optimal value is what an interior point gets right at these degenerate optima (many z,
    # weakly active s ≥ 0); slacks themselves are compared through their defining identity.
    np.testing.assert_allclose(
        (fast.slacks**2).sum(1).numpy(), (ref.slacks**2).sum(1).numpy(), atol=1e-8
    )
    resid = torch.clamp(torch.einsum("bpn,bn->bp", G, fast.z) - h, min=0.0)
    np.testing.assert_allclose(fast.slacks.numpy(), resid.numpy(), atol=1e-10)
    assert fast.limiting.any(dim=1).sum() >= 5  # the sample does contain infeasible sets
