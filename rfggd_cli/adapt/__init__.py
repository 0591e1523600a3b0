"""RFGGD parameter adaptation (paper §V): Case 1 / Case 2 directions, verification, trust region.

``RFGGD``, ``AdaptResult`` and ``AdaptSettings`` are imported from :mod:`rfggd_cli.adapt.rfggd`
on first use, so that reading a config (which needs only :mod:`rfggd_cli.adapt.registry`)
imports none of the solvers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rfggd_cli.adapt.rfggd import RFGGD as RFGGD
    from rfggd_cli.adapt.rfggd import AdaptResult as AdaptResult
    from rfggd_cli.adapt.rfggd import AdaptSettings as AdaptSettings

_LAZY = ("RFGGD", "AdaptResult", "AdaptSettings")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from rfggd_cli.adapt import rfggd

        return getattr(rfggd, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["RFGGD", "AdaptResult", "AdaptSettings"]
