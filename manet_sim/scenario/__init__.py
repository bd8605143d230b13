"""Scenario files: YAML in, a validated frozen Scenario out."""

from .errors import Problem, ScenarioError
from .load import build_scenario, load_scenario
from .model import ALGORITHMS, MAX_ROBOTS, Robot, RobotParams, Scenario

__all__ = [
    "ALGORITHMS", "MAX_ROBOTS", "Problem", "Robot", "RobotParams", "Scenario",
    "ScenarioError", "build_scenario", "load_scenario",
]
