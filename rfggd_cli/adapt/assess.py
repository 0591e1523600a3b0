r"""What a parameter vector θ is worth: its closed loop scored in the order RFGGD uses.

A rollout of θ over a horizon of ``steps`` has T feasible steps. Its **assessment** holds the
case (1: feasible throughout, T = steps; 2: first infeasible at step T), the **infeasibility**
I = ½ Σ_j s_j² of the failing step's minimum-slack problem, over the rows scaled to unit norm in
the inputs (ĝ_j = G_j,u/‖G_j,u‖₂, ĉ_j = C1_j/‖G_j,u‖₂, so that s_j is the distance in input
space by which row j must move, whatever units the user wrote it in: the ACC's barrier row has
coefficients of order 1/M = 6e-4 against the force bound's 1),

    min_{u, s} Σ_j s_j²   s.t.   ĝ_j u ≤ ĉ_j + s_j,  s ≥ 0   (at step T; s = 0 when feasible),

the limiting set L = {j : s_j > 0} (by row name; a conic controller's norm bounds with t_I > 0
too, :mod:`rfggd_cli.adapt.cone_slacks`), and the reward R = Σ_{k<T} r_k. CLF rows
never limit: each has its own slack δ_j, which satisfies it for any u. θ′ is better
than θ (:func:`better`) when, for θ Case 2, T′ > T or T′ = T with I′ < I; for θ Case 1, T′ =
steps and R′ ≥ R. A failing step that is not an infeasible QP (a numerical fault, a NaN state)
scores I = ∞, so it never counts as progress. :func:`objective` is the same order as one number,
for black-box optimisers.

**Ascent directions** (the objective c of the feasible-direction LP, :mod:`rfggd_cli.adapt.lp`):

* Case 1: c = ∇θR;
* Case 2, the paper's (``variant: paper`` and ``unconstrained``): c = Σ_{j∈L} s_j ∇θC1_j, the
  u-independent parts of the limiting rows, weighted by how much each must be relaxed;
* Case 2, exact (``verified``): c = −∇θ I. By the envelope theorem (the slack problem's
  multipliers are s), ∇θ I = Σ_j s_j ∇θ(ĝ_j z* − ĉ_j) at the slack problem's minimiser z*; with
  the row norms n_j = ‖G_j,u‖ held fixed (exact where they do not depend on θ: the car, the ACC,
  every bound row) and w_j = s_j/n_j,

      c = Σ_{j∈L} w_j (∇θ C1_j − ∇θG_j z*).

  The paper's variant uses the same weights without the G-term; where G does not depend on θ
  the two coincide. (The formulas below write s for w, which is the same when n_j = 1.)

**Input bounds in the conflict.** A bound row u_i ≤ ū has ∇θC1 = ∇θG = 0 (for a constant ū), so
it adds no term to c; it enters through the slacks: the slack problem splits the violation
between the barrier rows and the bound rows, and the barrier rows are relaxed by their share.
One barrier row that demands u ≥ −b(θ)/a(θ), i.e. −a u ≤ b with a > 0, against the bound
u ≤ ū conflicts when −b/a > ū. Both rows are active at the minimiser: s₁ = −a u − b,
s₂ = u − ū, and minimising s₁² + s₂² over u gives s₂ = a s₁, hence

    u* = (ū − a b)/(1 + a²),   s₁ = −(a ū + b)/(1 + a²) > 0,   s₂ = a s₁,
    c = −∇θI = s₁ (∇θb + u* ∇θa)        (:func:`case2_direction`, tested on this case).

Moving θ along c raises the barrier's offset b (and its gain a, weighted by where u* sits)
until −b/a comes down to ū: the direction makes room under the bound, and at first order I
decreases along every d with cᵀd > 0. The lower bound is the mirror image, a time-varying bound
ū(t, x) contributes −s_j ∇θ ū through x_T like any row, and several barriers share the
violation in proportion to their slacks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rfggd_cli.adapt.cone_slacks import StepCones, cone_direction, cone_slacks, step_cones
from rfggd_cli.closed_loop import Rollout, rollout
from rfggd_cli.control.scenario import Scenario
from rfggd_cli.qp.diagnose import diagnose_arrays
from rfggd_cli.qp.status import QPStatus
from rfggd_cli.sensitivity import RolloutJacobians, rollout_jacobians

# relative rounding allowance when comparing reward sums of two rollouts (Case 1 acceptance)
REWARD_TOL = 1e-12


@dataclass
class Assessment:
    """A rollout with what RFGGD needs from it (module docstring); once differentiated, the
    sensitivities and the LP objective ``direction`` c.

    slacks: s at the failing step (p,), zero off L (None when feasible); slack_z: the slack
    problem's minimiser z* (n_z,); limiting: names of the rows in L; weights: w = s/‖G_j,u‖, the
    weights of the Case-2 direction; cone_slacks: t_I of a conic controller's norm bounds (None
    for a QP controller); b: the cell of ``roll``.
    """

    roll: Rollout
    T: int
    case: int
    infeasibility: float
    reward: float
    slacks: np.ndarray | None
    slack_z: np.ndarray | None = None
    limiting: tuple[str, ...] = ()
    weights: np.ndarray | None = None
    jac: RolloutJacobians | None = None
    direction: np.ndarray | None = None
    b: int = 0
    failed: bool = False  # the rollout raised (a bug or a solver fault): the worst score
    cone_slacks: np.ndarray | None = None

    @property
    def theta(self) -> np.ndarray:
        return self.roll.theta[self.b]


def assess_thetas(
    scenario: Scenario,
    thetas: np.ndarray,
    steps: int,
    *,
    x0: np.ndarray | None = None,
    k0: int = 0,
    backend: str = "fast",
) -> list[Assessment]:
    """Roll out a batch of θ (K, n_θ) in one batched rollout (from x0 at step k0) and assess
    each."""
    thetas = np.atleast_2d(thetas)
    roll = rollout(scenario, thetas, steps, x0=x0, k0=k0, backend=backend)
    return assess_rollout(scenario, roll, steps)


def assess_rollout(scenario: Scenario, roll: Rollout, steps: int) -> list[Assessment]:
    """The assessment of every cell of a recorded rollout over a horizon of ``steps``."""
    n_u = scenario.dynamics.n_u
    out = []
    for b in range(roll.theta.shape[0]):
        T = int(roll.time_to_infeasibility[b])
        reward = float(np.sum(roll.rewards[:T, b])) if scenario.reward is not None else 0.0
        if T >= steps:
            out.append(Assessment(roll, T, 1, 0.0, reward, None, b=b))
            continue
        G, C1 = roll.G[T, b], roll.C1[T, b]
        finite = np.isfinite(G).all() and not np.isnan(C1).any()  # C1 = +inf: no constraint
        if roll.status[T, b] != QPStatus.INFEASIBLE or not finite:
            sl = np.zeros(C1.shape[0])  # a fault, not an infeasible QP: no direction, worst score
            out.append(Assessment(roll, T, 2, math.inf, reward, sl, b=b))
            continue
        cones = step_cones(scenario.controller, float(roll.t[T]), roll.x[T, b])
        sl, w, z, t_I = slacks_and_cones(G, C1, n_u, cones)
        score = 0.5 * float(sl @ sl + t_I @ t_I) if np.isfinite(sl).all() else math.inf
        limiting = tuple(named_slacks(scenario.controller, sl, t_I))
        out.append(
            Assessment(roll, T, 2, score, reward, np.nan_to_num(sl), z, limiting,
                       weights=np.nan_to_num(w), b=b,
                       cone_slacks=None if cones is None else np.nan_to_num(t_I))
        )  # fmt: skip
    return out


def minimum_slacks(
    G: np.ndarray, C1: np.ndarray, n_u: int, cones: StepCones | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slacks s (p,) of the row-normalised minimum-slack problem, zero off L, the direction
    weights w = s/‖G_j,u‖ (p,) and the minimiser z* (n_z,) (module docstring); ``cones``: a
    conic controller's cones at the step (:mod:`rfggd_cli.adapt.cone_slacks`)."""
    slacks, weights, z, _ = slacks_and_cones(G, C1, n_u, cones)
    return slacks, weights, z


def slacks_and_cones(
    G: np.ndarray, C1: np.ndarray, n_u: int, cones: StepCones | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`minimum_slacks` and the slacks t_I of the norm bounds' cones (none without them),
    so that I = ½(Σ s_j² + Σ t_I²) is the value whose gradient the Case-2 direction is.

    A CLF row … − δ_j ≤ … is satisfiable by its own slack δ_j, which no other row uses, so CLF
    rows never limit (s_j = 0, δ*_j = the least value that satisfies them, robust or not) and
    the problem is solved over u and the other rows only: left in, the free δ_j would make the
    optimal set unbounded (every larger δ_j is optimal too), which the solvers handle poorly.
    """
    clf_rows = np.abs(G[:, n_u:]).max(axis=1, initial=0.0) > 0
    rows = np.flatnonzero(~clf_rows)
    norms = np.linalg.norm(G[:, :n_u], axis=1)
    norms = np.where(norms > 0, norms, 1.0)
    slacks = np.zeros(C1.shape[0])
    if cones is not None:
        diag, s_all, limiting = cone_slacks(G, C1, norms, rows, n_u, cones)
        slacks[rows] = np.where(limiting[rows], s_all[rows], 0.0)
        t_I = np.where(diag.cone_limiting, diag.cone_slacks, 0.0)[: len(cones.norm_bounds)]
    else:
        diag = diagnose_arrays(G[rows, :n_u] / norms[rows, None], C1[rows] / norms[rows])
        slacks[rows] = np.where(diag.limiting, diag.slacks, 0.0)
        t_I = np.zeros(0)
    weights = slacks / norms
    u = diag.z
    z = np.zeros(G.shape[1])
    z[:n_u] = u
    sigmas = dict(cones.robust) if cones is not None else {}
    for j in np.flatnonzero(clf_rows):  # δ_i = the least value that satisfies row j
        col = n_u + int(np.flatnonzero(G[j, n_u:])[0])
        need = G[j, :n_u] @ u - C1[j] + sigmas.get(j, 0.0) * np.sqrt(1.0 + u @ u)
        z[col] = max(z[col], need / -G[j, col])
    return slacks, weights, z, t_I


def limiting_at_failure(scenario: Scenario, roll: Rollout, b: int = 0) -> tuple[str, ...]:
    """Names of the rows that limited cell ``b``'s failing step (empty if it never failed or
    the failure is a numerical fault rather than an infeasible QP)."""
    T = int(roll.time_to_infeasibility[b])
    if T >= roll.steps or roll.status[T, b] != QPStatus.INFEASIBLE or roll.G.shape[0] == 0:
        return ()
    G, C1 = roll.G[T, b], roll.C1[T, b]
    if not (np.isfinite(G).all() and not np.isnan(C1).any()):
        return ()
    cones = step_cones(scenario.controller, float(roll.t[T]), roll.x[T, b])
    slacks, _, _, t_I = slacks_and_cones(G, C1, scenario.dynamics.n_u, cones)
    return tuple(named_slacks(scenario.controller, slacks, t_I))


def named_slacks(controller: Any, slacks: np.ndarray, t_I: np.ndarray) -> dict[str, float]:
    """The limiting set by name with its slacks: the rows with s_j > 0 (``row_names``), then
    the norm bounds with t_I > 0 (``norm_<inputs>``)."""
    out = {n: float(v) for n, v in zip(controller.row_names, slacks, strict=True) if v > 0}
    names = [nb.name for nb in controller.norm_bounds]
    out |= {n: float(v) for n, v in zip(names, t_I, strict=False) if v > 0}
    return out


def assess_theta(scenario: Scenario, theta: np.ndarray, steps: int, **kw: object) -> Assessment:
    """Roll out one θ and assess it (see :func:`assess_thetas`)."""
    return assess_thetas(scenario, theta, steps, **kw)[0]  # type: ignore[arg-type]


def differentiate(scenario: Scenario, a: Assessment, *, exact: bool = True) -> Assessment:
    """Add the sensitivities and the LP objective c (module docstring): ∇θR in Case 1; in
    Case 2 −∇θI (``exact``) or the paper's Σ s_j ∇θC1_j."""
    if a.jac is None:
        a.jac = rollout_jacobians(scenario, a.roll, a.b)
    if a.case == 1:
        a.direction = a.jac.d_reward
        return a
    d_G = a.jac.d_G_fail if exact and a.slack_z is not None else None
    weights = a.weights if a.weights is not None else a.slacks
    a.direction = case2_direction(weights, a.jac.d_C1_fail, d_G, a.slack_z)
    if d_G is not None and a.cone_slacks is not None:  # the cones' data move with x_T too
        x_T, d_x = a.roll.x[a.T, a.b], a.jac.d_x[a.T]
        a.direction = a.direction + cone_direction(
            scenario.controller, float(a.roll.t[a.T]), x_T, d_x, a.slack_z, weights, a.cone_slacks
        )
    return a


def case2_direction(
    slacks: np.ndarray,
    d_C1: np.ndarray,
    d_G: np.ndarray | None = None,
    z: np.ndarray | None = None,
) -> np.ndarray:
    """c = Σ_j s_j (∇θC1_j − ∇θG_j z*) (module docstring); without ``d_G`` the paper's
    Σ_j s_j ∇θC1_j. slacks (p,), d_C1 (p, n_θ), d_G (p, n_z, n_θ), z (n_z,) -> (n_θ,).
    Rows dropped as infinite (+inf C1) have s_j = 0 and contribute nothing."""
    live = slacks > 0
    c = slacks[live] @ np.nan_to_num(d_C1[live], posinf=0.0, neginf=0.0)
    if d_G is not None and z is not None:
        c = c - np.einsum("p,pnt,n->t", slacks[live], d_G[live], z)
    return c


def assess_and_differentiate(
    scenario: Scenario, theta: np.ndarray, steps: int, *, exact: bool = True, **kw: object
) -> Assessment:
    """:func:`assess_theta` + :func:`differentiate` (one rollout and one sensitivity pass)."""
    return differentiate(scenario, assess_theta(scenario, theta, steps, **kw), exact=exact)


def better(new: Assessment, old: Assessment, steps: int) -> bool:
    """The acceptance order (module docstring)."""
    if old.case == 1:
        return new.T >= steps and new.reward >= old.reward - REWARD_TOL * (1 + abs(old.reward))
    if new.T != old.T:
        return new.T > old.T
    return new.infeasibility < old.infeasibility


def objective(a: Assessment, steps: int, reward_scale: float = 1.0) -> float:
    """The acceptance order as one number to maximise (for black-box optimisers):

        T + 1/(2 (1 + I))                        when infeasible at step T < steps,
        steps + 1 + ½ + arctan(R / scale)/π      when feasible throughout,

    so a longer horizon always wins, then a smaller infeasibility, then a larger reward (the
    arctan keeps R's order inside (steps + 1, steps + 2)). Its tails are algebraic, not
    exponential: rewards of hundreds (the leader-follower's sums are about 350) stay apart by
    about ΔR/(πR²), far above float rounding, where a logistic would round them all to 1 and
    leave a black-box optimiser a flat objective. ``reward_scale`` (> 0) is where the arctan
    bends; an order-preserving choice, it changes no comparison.
    """
    if a.T < steps:
        return a.T + 0.5 / (1.0 + a.infeasibility) if math.isfinite(a.infeasibility) else a.T
    return steps + 1.5 + math.atan(a.reward / reward_scale) / math.pi


__all__ = [
    "Assessment",
    "assess_and_differentiate",
    "assess_rollout",
    "assess_theta",
    "assess_thetas",
    "better",
    "differentiate",
    "limiting_at_failure",
    "minimum_slacks",
    "named_slacks",
    "objective",
    "slacks_and_cones",
]
