"""The model library: automata built with the public ``hybrid`` API.

Each model module has ``build(...) -> hybrid.Automaton``.  Models shipped as
files (``*.toml`` next to this module) are read with :func:`load_builtin`.

>>> from models import available, load_builtin
>>> "thermostat" in available()
True
>>> load_builtin("thermostat").name
'thermostat'
"""

from __future__ import annotations

from pathlib import Path

import hybrid

HERE = Path(__file__).parent


def available() -> list[str]:
    """Names of the model files shipped with the library."""
    return sorted(p.stem for p in HERE.glob("*.toml"))


def path_of(name: str) -> Path:
    """The path of a shipped model file."""
    path = HERE / f"{name}.toml"
    if not path.exists():
        raise hybrid.ModelError(f"no shipped model '{name}' (available: {', '.join(available())})")
    return path


def load_builtin(name: str) -> hybrid.Automaton:
    """Load a shipped model file by name."""
    return hybrid.load(path_of(name))
