r"""The scene of a planar system: where its obstacles and its goal lie in the plane.

``system.plane: {x: px, y: py}`` names the two states that are a position (``heading``: an
optional third, an angle in radians). A barrier whose h, with the constants' values, is a
function of the plane's coordinates p = (x, y) alone of one of the forms

    a‖p‖² + bᵀp + d  (a ≠ 0):  a disc, centre c = −b/(2a), radius r = √(‖c‖² − d/a); h ≥ 0
                                outside it for a > 0 (an obstacle), inside for a < 0 (a region
                                to stay in);
    nᵀp + d:                    a half-plane, safe where nᵀp + d ≥ 0,

is drawn as that shape; ``draw:`` declares the shape instead (``{disc: [cx, cy, r]}``,
``{half_plane: [nx, ny, d]}``, ``{hide: true}``) where h has another form (a moving or an
elliptic obstacle, a barrier on the velocities). A CLF's goal is the minimiser of V over the
plane with every other state at zero (V a positive definite quadratic in p there), e.g. (gx, gy)
for V = ‖v + k(p − g)‖². Found once per system, in plain numbers (:func:`scene_of`), the scene
goes into the scenario's ``info["scene"]`` and so into ``metrics.json``, where the scene figure
(:mod:`rfggd_cli.plots.scene`) reads it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import sympy

from rfggd_cli.expressions import parse_expression


def scene_of(block: Any) -> dict[str, Any] | None:
    """The scene of an expression system's block (a ``SystemConfig``), None without a plane:
    ``{"x", "y", "heading", "obstacles": [{"name", "kind", ...}], "goal": [x, y] or None}``."""
    plane = block.plane
    if plane is None:
        return None
    states = {name: sympy.Symbol(name, real=True) for name in (*block.states, *block.signals)}
    names: dict[str, Any] = {**states, "t": sympy.Symbol("t", real=True)}
    names.update({k: sympy.Float(v) for k, v in block.constants.items()})
    px, py = states[plane.x], states[plane.y]
    obstacles = []
    for barrier in block.barriers:
        shape = _declared(barrier.draw) if barrier.draw is not None else _shape(
            _parsed(barrier.h, names), px, py)  # fmt: skip
        if shape is not None:
            obstacles.append({"name": barrier.name, **shape})
    goal = None
    others = {s: 0 for s in states.values() if s not in (px, py)}
    for clf in block.clfs:
        goal = goal or _goal(_parsed(clf.V, names), px, py, others)
    return {"x": plane.x, "y": plane.y, "heading": plane.heading, "obstacles": obstacles,
            "goal": goal}  # fmt: skip


def _parsed(text: Any, names: Mapping[str, Any]) -> sympy.Expr | None:
    try:
        return sympy.expand(parse_expression(text, names))
    except Exception:  # the system's own checks say what is wrong with an expression
        return None


def _declared(draw: Any) -> dict[str, Any] | None:
    if draw.hide:
        return None
    if draw.disc is not None:
        cx, cy, r = (float(v) for v in draw.disc)
        return {"kind": "disc", "centre": [cx, cy], "radius": r, "declared": True}
    nx, ny, d = (float(v) for v in draw.half_plane)
    return {"kind": "half_plane", "normal": [nx, ny], "offset": d, "declared": True}


def _coefficients(expr: sympy.Expr | None, px: Any, py: Any) -> dict[tuple[int, int], float]:
    """{(i, j): coefficient of px^i py^j} of a polynomial of degree ≤ 2 in (px, py) with number
    coefficients; empty when ``expr`` is anything else."""
    if expr is None or not expr.free_symbols or not expr.free_symbols <= {px, py}:
        return {}
    try:
        poly = sympy.Poly(expr, px, py)
    except sympy.PolynomialError:
        return {}
    if poly.total_degree() > 2:
        return {}
    out = {}
    for monomial, c in poly.terms():
        value = complex(c)
        if value.imag or not math.isfinite(value.real):
            return {}
        out[monomial] = value.real
    return out


def _shape(expr: sympy.Expr | None, px: Any, py: Any) -> dict[str, Any] | None:
    """A disc or a half-plane (module docstring), or None for any other h."""
    c = _coefficients(expr, px, py)
    a, axy, ayy = c.get((2, 0), 0.0), c.get((1, 1), 0.0), c.get((0, 2), 0.0)
    b = (c.get((1, 0), 0.0), c.get((0, 1), 0.0))
    d = c.get((0, 0), 0.0)
    if not c:
        return None
    if a == 0.0 and ayy == 0.0 and axy == 0.0:
        if b == (0.0, 0.0):
            return None
        return {"kind": "half_plane", "normal": list(b), "offset": d, "declared": False}
    if axy != 0.0 or not math.isclose(a, ayy, rel_tol=1e-12):
        return None
    centre = [-b[0] / (2 * a), -b[1] / (2 * a)]
    r2 = centre[0] ** 2 + centre[1] ** 2 - d / a
    if not r2 > 0:
        return None
    kind = "disc" if a > 0 else "keep_in"
    return {"kind": kind, "centre": centre, "radius": math.sqrt(r2), "declared": False}


def _goal(
    expr: sympy.Expr | None, px: Any, py: Any, others: Mapping[Any, Any]
) -> list[float] | None:
    """The minimiser over (px, py) of V with the other states at zero, where V is a positive
    definite quadratic there."""
    if expr is None:
        return None
    c = _coefficients(sympy.expand(expr.subs(others)), px, py)
    if not c:
        return None
    H = ((2 * c.get((2, 0), 0.0), c.get((1, 1), 0.0)), (c.get((1, 1), 0.0), 2 * c.get((0, 2), 0.0)))
    det = H[0][0] * H[1][1] - H[0][1] ** 2
    if not (H[0][0] > 0 and det > 0):
        return None
    g = (c.get((1, 0), 0.0), c.get((0, 1), 0.0))
    return [(-H[1][1] * g[0] + H[0][1] * g[1]) / det, (H[1][0] * g[0] - H[0][0] * g[1]) / det]


__all__ = ["scene_of"]
