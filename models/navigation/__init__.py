"""The reactive navigation architecture of the reference paper, as one hybrid automaton.

>>> from models.navigation import random_scenario, run
>>> result = run(random_scenario(3, seed=1))
>>> result.outcome
'reached'
"""

from .model import build
from .run import NavigationResult, clearance, run
from .scenario import Obstacle, Params, Scenario, random_scenario

__all__ = ["Obstacle", "Params", "Scenario", "random_scenario", "build", "run", "NavigationResult", "clearance"]
