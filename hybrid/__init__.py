"""hybrid: declare hybrid automata, simulate them with exact event localisation.

>>> import hybrid
>>> m = hybrid.Automaton("decay", states=["x"], params={"k": 1.0},
...     modes=[hybrid.Mode("on", {"x": "-k*x"})], transitions=[],
...     initial={"mode": "on", "state": {"x": 1.0}})
>>> round(hybrid.simulate(m, 1.0, rtol=1e-10).final_state["x"], 6)
0.367879
"""

from .errors import ModelError, SimulationError
from .expr import symbols
from .graph import draw, to_dot
from .io import dump, dumps, fingerprint, load
from .model import Automaton, Event, Mode, Transition, from_dict
from .simulate import TERMINATIONS, evaluate, simulate
from .symbolic import SymbolicView, symbolic
from .trajectory import EventRecord, HybridTrajectory, Jump

__all__ = ["Automaton", "Mode", "Transition", "Event", "EventRecord", "HybridTrajectory", "Jump", "ModelError", "SimulationError", "fingerprint",
           "simulate", "TERMINATIONS", "evaluate", "symbolic", "SymbolicView", "load", "dump", "dumps", "from_dict", "to_dot", "draw", "symbols"]
__version__ = "0.1.0"
