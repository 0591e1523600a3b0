"""The lines ``rfggd validate`` prints for a controller's second-order cones."""

from __future__ import annotations

from typing import Any

from rfggd_cli.config.models import ExperimentConfig


def _text(value: Any) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def cone_lines(config: ExperimentConfig) -> list[str]:
    """One ``# cone …`` line per norm bound (``controller.input_norm_bounds``) and per robust
    barrier or CLF row (``system.barriers.i.robust``, ``system.clfs.j.robust``)."""
    lines = []
    for i, nb in enumerate(config.controller.input_norm_bounds or ()):
        inputs = ", ".join(nb.inputs)
        lines.append(f"# cone norm_{'_'.join(nb.inputs)}: ‖({inputs})‖₂ ≤ {_text(nb.max)}  "
                     f"(controller.input_norm_bounds.{i}: a second-order cone of size "
                     f"{len(nb.inputs) + 1}; the controller is an SOCP)")  # fmt: skip
    block = config.block
    n_u = len(config.spec.input_names(block))
    for kind, group in (("cbf", "barriers"), ("clf", "clfs")):
        for i, cert in enumerate(getattr(block, group, None) or ()):
            robust = getattr(cert, "robust", None)
            if robust is None:
                continue
            lines.append(f"# cone {kind}_{cert.name}: margin ≥ σ‖(1, u)‖₂ with σ = "
                         f"{_text(robust.sigma)}  (system.{group}.{i}.robust: the row as a "
                         f"second-order cone of size {n_u + 2}; the controller is an "
                         "SOCP)")  # fmt: skip
    return lines


__all__ = ["cone_lines"]
