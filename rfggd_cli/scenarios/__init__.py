"""Scenarios: the car (paper Example 2) and the leader-follower (Example 1); a registry."""

from rfggd_cli.scenarios.base import Scenario as Scenario
from rfggd_cli.scenarios.registry import build_scenario as build_scenario
