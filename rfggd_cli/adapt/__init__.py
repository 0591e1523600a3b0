"""RFGGD parameter adaptation (paper §V): Case 1 / Case 2 directions, verification, trust region."""

from rfggd_cli.adapt.rfggd import RFGGD as RFGGD
from rfggd_cli.adapt.rfggd import AdaptResult as AdaptResult
from rfggd_cli.adapt.rfggd import AdaptSettings as AdaptSettings
