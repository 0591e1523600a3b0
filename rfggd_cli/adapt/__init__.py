"""Parameter adaptation (paper §V): RFGGD, robust RFGGD and black-box methods behind one protocol.

:mod:`~rfggd_cli.adapt.settings` (the settings and their defaults) and
:mod:`~rfggd_cli.adapt.registry` (the table of methods) import nothing heavy: reading a config
needs only them. ``RFGGD`` and ``AdaptResult`` are imported from :mod:`rfggd_cli.adapt.rfggd` on
first use (a lazy import for start-up time: it brings Clarabel and SciPy's sparse matrices).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rfggd_cli.adapt.settings import AdaptSettings as AdaptSettings
from rfggd_cli.adapt.settings import RobustSettings as RobustSettings

if TYPE_CHECKING:
    from rfggd_cli.adapt.rfggd import RFGGD as RFGGD
    from rfggd_cli.adapt.rfggd import AdaptResult as AdaptResult

_LAZY = ("RFGGD", "AdaptResult")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from rfggd_cli.adapt import rfggd  # start-up time (module docstring)

        return getattr(rfggd, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["RFGGD", "AdaptResult", "AdaptSettings", "RobustSettings"]
