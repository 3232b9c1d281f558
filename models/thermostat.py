"""Thermostat with hysteresis, shipped as ``thermostat.toml``; closed forms here.

In ``heating`` the temperature relaxes to ``T_heat`` at rate ``a``, in
``idle`` to ``T_amb``; the heater switches off at ``high`` and on at ``low``.

>>> m = build()
>>> [round(t, 6) for t in switch_times(m, 3)]
[2.231436, 6.286087, 10.340738]
"""

from __future__ import annotations

import math

import hybrid

from . import load_builtin


def build(**params: float) -> hybrid.Automaton:
    """The shipped thermostat, with optional parameter values."""
    model = load_builtin("thermostat")
    return model.with_params(**params) if params else model


def switch_times(model: hybrid.Automaton, count: int) -> list[float]:
    """Closed-form switching times from the initial state (heating, low < x0 < high)."""
    p = model.params
    a, hot, amb, low, high = p["a"], p["T_heat"], p["T_amb"], p["low"], p["high"]
    x0 = model.initial["state"]["x"]
    heat = math.log((hot - low) / (hot - high)) / a
    cool = math.log((high - amb) / (low - amb)) / a
    times = [math.log((hot - x0) / (hot - high)) / a]
    while len(times) < count:
        times.append(times[-1] + (cool if len(times) % 2 == 1 else heat))
    return times[:count]
