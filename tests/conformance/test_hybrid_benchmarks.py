"""Conformance: classic hybrid benchmarks with closed forms, on all six steppers.

Ball in a box, the elastic ball over a long horizon, simultaneous guards decided by priority with a
jump chain, a guard exactly on a solver step end, a guard holding at t0, an oscillating time guard,
backward integration, and record-only events attached to modes and to the automaton.  Each test
states its closed form; tolerances are those of conformance_util (crossing_tol, guard_tol, locate_tol,
state_tol) with rtol = 1e-10, atol = 1e-12 unless a test says otherwise.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hybrid
from conformance_util import (solver, ATOL, METHODS, RTOL, automaton, crossing_tol, guard_tol, locate_tol, mode, records,
                              relation_tol, state_tol, times)


# --- bouncing balls -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_ball_in_a_box_elastic(method):
    """Ball in a box: floor and two walls, all elastic (e = 1).

    x'' = -9.81 from x = 5 at rest (floor "x <= 0 and v < 0", v := -v); y' = w = 1.7 between walls at
    y = 0 and y = 3 ("y >= 3 and w > 0" / "y <= 0 and w < 0", w := -w); on (0, 12).
    Closed form: floor impacts at (2k - 1) T1, T1 = sqrt(2*5/9.81) = 1.00964 (6 of them before 12); wall
    impacts at k L/|w| = 1.76471 k (6 of them), alternately right and left; no two impacts coincide
    (closest: 7.0675 and 7.0588).  Elastic: every floor impact has v = -g T1, every wall impact
    |w| = 1.7.  Times to crossing_tol (rate: the impact speed, scale 5).
    """
    g, h, speed, width = 9.81, 5.0, 1.7, 3.0
    t1 = math.sqrt(2 * h / g)
    model = automaton(["x", "v", "y", "w"], [mode("box", {"x": "v", "v": "-g", "y": "w"})],
                      [hybrid.Transition("box", "box", "x <= 0 and v < 0", {"v": "-v"}, label="floor"),
                       hybrid.Transition("box", "box", "y >= L and w > 0", {"w": "-w"}, label="right"),
                       hybrid.Transition("box", "box", "y <= 0 and w < 0", {"w": "-w"}, label="left")],
                      x0={"x": h, "v": 0.0, "y": 0.0, "w": speed}, params={"g": g, "L": width})
    traj = hybrid.simulate(model, 12.0, **solver(method), rtol=RTOL, atol=ATOL)
    expected = sorted([((2 * k - 1) * t1, "floor") for k in range(1, 7)] +
                      [(k * width / speed, "right" if k % 2 else "left") for k in range(1, 7)])
    assert [jp.label for jp in traj.jumps] == [label for _, label in expected]
    assert_allclose(times(traj.jumps), [t for t, _ in expected], rtol=0, atol=crossing_tol(speed, scale=h))
    for jp in traj.jumps:
        if jp.label == "floor":
            assert jp.pre["v"] == pytest.approx(-g * t1, abs=state_tol(g * t1))
        else:
            assert abs(jp.pre["w"]) == speed and jp.post["w"] == -jp.pre["w"]


@pytest.mark.parametrize("method", METHODS)
def test_elastic_ball_100_bounces(method):
    """The elastic ball (e = 1) over a long horizon: 100 bounces.

    After SciML/OrdinaryDiffEq.jl test/Integrators_I/event_detection_tests.jl ("Bouncing Ball", u0 = (50, 0),
    g = 9.8, tspan 10000, ContinuousCallback(u[1], v := -v), expected minimum(u) > -40: the ball must not
    fall through the floor over 1500 bounces); shortened here to 100 bounces for time.
    Closed form: impacts at (2k - 1) T1, T1 = sqrt(2*50/9.8) = 3.19438, k = 1..100 (run to 200 T1).
    Expected: the 100 impact times to crossing_tol(g T1, scale 50) = 1.6e-8 (the state error does not
    decay: e = 1), the ball never below the floor by more than the relation band (relation_tol), and its
    speed at impact g T1 at every bounce.
    """
    g, h = 9.8, 50.0
    t1 = math.sqrt(2 * h / g)
    model = automaton(["x", "v"], [mode("fly", {"x": "v", "v": "-g"})],
                      [hybrid.Transition("fly", "fly", "x <= 0 and v < 0", {"v": "-v"}, label="bounce")],
                      x0={"x": h, "v": 0.0}, params={"g": g})
    traj = hybrid.simulate(model, 200 * t1, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final"
    assert len(traj.jumps) == 100
    assert_allclose(times(traj.jumps), (2 * np.arange(1, 101) - 1) * t1, rtol=0,
                    atol=crossing_tol(g * t1, scale=h))
    assert traj.state("x").min() >= -relation_tol(g * t1, 0.0, 200 * t1)
    assert_allclose([jp.pre["v"] for jp in traj.jumps], -g * t1, rtol=0, atol=state_tol(g * t1))


# --- simultaneous guards, priorities, jump chains -------------------------------------------------------------

def simultaneous(p_state, p_time):
    """x' = 1 from 0: "x >= 1" (a -> b) and "t >= 1" (a -> c) hold from the same instant t = 1.

    From b, "t >= 1" (b -> d, terminal) holds at once: a jump chain a -> b -> d at t = 1.
    """
    return automaton(["x"], [mode("a", {"x": "1"}), mode("b", {"x": "1"}), mode("c", {"x": "2"}),
                             mode("d", {}, terminal=True)],
                     [hybrid.Transition("a", "b", "x >= 1", {"x": "x + 10"}, priority=p_state, label="by state"),
                      hybrid.Transition("a", "c", "t >= 1", priority=p_time, label="by time"),
                      hybrid.Transition("b", "d", "t >= 1", label="chain")],
                     x0={"x": 0.0})


@pytest.mark.parametrize("method", METHODS)
def test_simultaneous_guards_priority_and_chain(method):
    """Two different relations crossing at one instant; the larger priority fires (docs/semantics.md).

    x = t exactly (x' = 1), so "x >= 1" and "t >= 1" both first hold at t = 1 (within guard_tol).
    Priority 2 on the state guard: a -> b (x := 11), then b's "t >= 1" holds at once: b -> d in a chain,
    j = 0, 1 at the same t, termination "terminal".  Priority 2 on the time guard: a -> c only; c has
    x' = 2, so x(3) = 1 + 2*2 = 5.  Equal priorities: SimulationError naming both; ties="declaration"
    takes the first declared (the state guard).  One-state model.
    """
    traj = hybrid.simulate(simultaneous(2, 1), 3.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "terminal"
    assert [(jp.label, jp.j) for jp in traj.jumps] == [("by state", 0), ("chain", 1)]
    assert traj.jumps[0].t == traj.jumps[1].t == pytest.approx(1.0, abs=guard_tol(1.0, scale=2.0))
    assert traj.jumps[1].pre["x"] == pytest.approx(11.0, abs=state_tol(11.0))
    assert list(traj.j[-3:]) == [0, 1, 2] and list(traj.mode[-3:]) == ["a", "b", "d"]

    other = hybrid.simulate(simultaneous(1, 2), 3.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert [jp.label for jp in other.jumps] == ["by time"] and other.final_mode == "c"
    assert other.final_state["x"] == pytest.approx(5.0, abs=state_tol(5.0))

    with pytest.raises(hybrid.SimulationError, match=r"'by state' \(guard [^)]*\) and 'by time' \(guard [^)]*\)"):
        hybrid.simulate(simultaneous(0, 0), 3.0, **solver(method), rtol=RTOL, atol=ATOL)
    tie = hybrid.simulate(simultaneous(0, 0), 3.0, **solver(method), rtol=RTOL, atol=ATOL, ties="declaration")
    assert [jp.label for jp in tie.jumps] == ["by state", "chain"]


# --- a guard on a step end, at t0 -------------------------------------------------------------------------

@pytest.mark.parametrize("guard", ["t >= 0.5", "x >= 0.5"])
@pytest.mark.parametrize("method", METHODS)
def test_guard_exactly_on_a_step_end(method, guard):
    """A guard whose boundary is exactly a solver step end.

    x' = 1 from 0 with first_step = max_step = 0.125: the steppers (no error, so no step change) end
    steps at 0.125 k exactly, and 0.5 is one of them.  Expected: one jump a -> b at t = 0.5 (time guard:
    locate_tol; state guard: guard_tol, x >= 0.5 holding within its relation band), 0.5 present in
    traj.t exactly twice for the time guard (the pre- and post-jump samples, no duplicate step-end sample),
    then x' = -1 in b: x(1) = x(0.5) - 0.5 = 0.  One-state model.
    """
    model = automaton(["x"], [mode("a", {"x": "1"}), mode("b", {"x": "-1"})],
                      [hybrid.Transition("a", "b", guard, label="half")], x0={"x": 0.0})
    traj = hybrid.simulate(model, 1.0, **solver(method), first_step=0.125, max_step=0.125, rtol=RTOL, atol=ATOL)
    (jump,) = traj.jumps
    if guard.startswith("t"):
        assert jump.t == pytest.approx(0.5, abs=locate_tol(0.5))
        assert np.count_nonzero(traj.t == 0.5) == 2
    else:
        assert jump.t == pytest.approx(0.5, abs=guard_tol(1.0, scale=1.0, t=0.5))
    assert traj.final_state["x"] == pytest.approx(0.0, abs=2 * guard_tol(1.0, scale=1.0, t=0.5) + state_tol(1.0))
    assert traj.t[-1] == 1.0 and traj.final_mode == "b"


@pytest.mark.parametrize("backward", [False, True], ids=["forward", "backward"])
@pytest.mark.parametrize("x0", [0.0, 1.0], ids=["on-boundary", "inside"])
@pytest.mark.parametrize("method", METHODS)
def test_guard_holding_at_t0_fires_at_once(method, x0, backward):
    """A guard that holds at the initial state fires at t0 (transitions are urgent: docs/semantics.md).

    Mode a (x' = 1) with guard "x >= 0" to b (x' = -1, reset x := x + 1), starting at t0 = 2 with x0 on
    the boundary (0) or inside (1); integrated to 5, or backward to -1.  Expected: the jump at t0 exactly,
    traj.t starting [2, 2] with j [0, 1] and modes [a, b], and then b's flow: x(t_final) = x0 + 1 - 3
    forward, x0 + 1 + 3 backward (x' = -1 run backward for 3).  One-state model.
    """
    t_span = (2.0, -1.0) if backward else (2.0, 5.0)
    model = automaton(["x"], [mode("a", {"x": "1"}), mode("b", {"x": "-1"})],
                      [hybrid.Transition("a", "b", "x >= 0", {"x": "x + 1"}, label="start")], x0={"x": x0})
    traj = hybrid.simulate(model, t_span, **solver(method), rtol=RTOL, atol=ATOL)
    (jump,) = traj.jumps
    assert jump.t == 2.0 and jump.j == 0 and jump.pre == {"x": x0} and jump.post == {"x": x0 + 1}
    assert list(traj.t[:2]) == [2.0, 2.0] and list(traj.j[:2]) == [0, 1] and list(traj.mode[:2]) == ["a", "b"]
    expected = x0 + 1 + (3.0 if backward else -3.0)
    assert traj.final_state["x"] == pytest.approx(expected, abs=state_tol(5.0))
    assert traj.t[-1] == t_span[1]


# --- an oscillating time guard ---------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_oscillating_time_guard(method):
    """Guards on sin(w t) with hysteresis, on a one-state model with x' = 1 (mode lo) and x' = -1 (mode hi).

    lo -> hi when sin(w t) >= 0.5, hi -> lo when sin(w t) <= -0.5, w = 2 pi, on (0, 5.25).  Closed form:
    sin(w t) rises through 0.5 at t = 1/12 + k and falls through -0.5 at t = 7/12 + k: jumps at
    1/12, 7/12, 13/12, ..., 5 + 1/12 (11 jumps), alternating; x(t) is the integral of +-1 between them.
    The relation oscillates much faster than the steps x' = +-1 needs (its steps would grow without
    bound), so max_step = 0.05 (docs/semantics.md: bound the step for fast relations; 20 steps per
    period).  Times to guard_tol with rate |d/dt sin(w t)| = w cos(pi/6), relation scale |sin| + 0.5 <= 1.5,
    t <= t_final (~5e-14).
    """
    w = 2 * math.pi
    model = automaton(["x"], [mode("lo", {"x": "1"}), mode("hi", {"x": "-1"})],
                      [hybrid.Transition("lo", "hi", "sin(w*t) >= 0.5", label="up"),
                       hybrid.Transition("hi", "lo", "sin(w*t) <= -0.5", label="down")],
                      x0={"x": 0.0}, params={"w": w})
    t_final = 5.25
    traj = hybrid.simulate(model, t_final, **solver(method), rtol=RTOL, atol=ATOL, max_step=0.05)
    switch = sorted([1 / 12 + k for k in range(6)] + [7 / 12 + k for k in range(5)])
    assert [jp.label for jp in traj.jumps] == ["up", "down"] * 5 + ["up"]
    assert_allclose(times(traj.jumps), switch, rtol=0, atol=guard_tol(w * math.cos(math.pi / 6), scale=1.5, t=t_final))
    edges = [0.0] + switch + [t_final]
    x_final = sum((b - a) * (1 if k % 2 == 0 else -1) for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])))
    assert traj.final_state["x"] == pytest.approx(x_final, abs=state_tol(5.0))


# --- backward integration ----------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_backward_exponential(method):
    """Brief item 1: x' = -x integrated backward from x(1) = 1 to t = 0: x(0) = x(1) e.

    Mirrored rules: traj.t non-increasing from 1 to 0; the dense output at 0.5 is e^{0.5}; t_eval given
    in decreasing order is taken as the samples.  One-state model.  States to state_tol(e).
    """
    model = automaton(["x"], [mode("m", {"x": "-x"})], x0={"x": 1.0})
    traj = hybrid.simulate(model, (1.0, 0.0), **solver(method), rtol=RTOL, atol=ATOL, dense_output=True)
    assert traj.termination == "t_final" and traj.t[0] == 1.0 and traj.t[-1] == 0.0
    assert np.all(np.diff(traj.t) <= 0)
    assert traj.final_state["x"] == pytest.approx(math.e, abs=state_tol(math.e))
    assert traj.at(0.5)["x"] == pytest.approx(math.exp(0.5), abs=state_tol(math.e))
    t_eval = [1.0, 0.75, 0.5, 0.25, 0.0]
    sampled = hybrid.simulate(model, (1.0, 0.0), **solver(method), rtol=RTOL, atol=ATOL, t_eval=t_eval)
    assert list(sampled.t) == t_eval
    assert_allclose(sampled.state("x"), np.exp(1.0 - np.array(t_eval)), rtol=0, atol=state_tol(math.e))


@pytest.mark.parametrize("method", METHODS)
def test_backward_guard_fires_first_in_the_direction_of_integration(method):
    """Brief item 1: a guard backward in time, with a second guard that would hold earlier in t but later in the run.

    x' = -x backward from x(1) = 1: x(t) = e^{1 - t} grows as t decreases.  "x >= 2" (a -> b, x := 1)
    first holds, going backward, at t1 = 1 - ln 2; in b (x' = -x again) "t <= 0.1" fires at 0.1 into c.
    Expected: jumps in the order taken [grow (t1), late (0.1)], j 0 then 1, traj.t non-increasing;
    after t1 x = e^{t1 - t}, so at 0.1 x = e^{t1 - 0.1} and, in c (x' = 0), x(0) = e^{0.9 - ln 2} = e^{0.9}/2.
    t1 to crossing_tol(2, scale 2) (rate |x'| = 2 at x = 2); the time guard to locate_tol.  One-state model.
    """
    model = automaton(["x"], [mode("a", {"x": "-x"}), mode("b", {"x": "-x"}), mode("c", {})],
                      [hybrid.Transition("a", "b", "x >= 2", {"x": "1"}, label="grow"),
                       hybrid.Transition("b", "c", "t <= 0.1", label="late")], x0={"x": 1.0})
    traj = hybrid.simulate(model, (1.0, 0.0), **solver(method), rtol=RTOL, atol=ATOL)
    assert [(jp.label, jp.j) for jp in traj.jumps] == [("grow", 0), ("late", 1)]
    t1 = 1 - math.log(2)
    assert traj.jumps[0].t == pytest.approx(t1, abs=crossing_tol(2.0, scale=2.0))
    assert traj.jumps[1].t == pytest.approx(0.1, abs=locate_tol(1.0))
    assert np.all(np.diff(traj.t) <= 0) and np.all(np.diff(traj.j) >= 0)
    assert traj.final_state["x"] == pytest.approx(math.exp(0.9) / 2, abs=state_tol(2.0))


# --- record-only events in a hybrid run ----------------------------------------------------------------------

def up_and_down(events_a=None, events=None):
    """x' = 1 in a until x >= 1, then x' = -1 in b."""
    return automaton(["x"], [mode("a", {"x": "1"}, events=events_a), mode("b", {"x": "-1"})],
                     [hybrid.Transition("a", "b", "x >= 1", label="turn")], x0={"x": 0.0}, events=events)


@pytest.mark.parametrize("method", METHODS)
def test_events_attach_to_modes_and_to_the_automaton(method):
    """Brief item 2: a mode's events are active in that mode only, the automaton's in every mode.

    Mode a carries "x - 0.25" (quarter), the automaton "x - 0.5" (half); x rises to 1 (turn at t = 1),
    then falls.  Closed form: quarter at 0.25 (a, j 0, +1); half at 0.5 (a, j 0, +1) and 1.5 (b, j 1, -1);
    quarter is not recorded at 1.75 (b).  Records in the order met, each with its state (x = level).
    Times to crossing_tol(1); one-state model.
    """
    model = up_and_down([hybrid.Event("x - 0.25", name="quarter")], [hybrid.Event("x - 0.5", name="half")])
    traj = hybrid.simulate(model, 1.9, **solver(method), rtol=RTOL, atol=ATOL)
    got = [(r.name, r.mode, r.j, r.direction) for r in traj.events]
    assert got == [("quarter", "a", 0, +1), ("half", "a", 0, +1), ("half", "b", 1, -1)]
    assert_allclose(times(traj.events), [0.25, 0.5, 1.5], rtol=0, atol=crossing_tol(1.0) + guard_tol(1.0))
    assert_allclose([r.state["x"] for r in traj.events], [0.25, 0.5, 0.5], rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_terminal_event_count_across_a_jump(method):
    """Brief item 2: terminal=n counts crossings across jumps (scipy's terminal count, in hybrid time).

    The automaton event "x - 0.5" with terminal=2 on the up-and-down run: the first crossing at 0.5 (a),
    the second at 1.5 (b) after the jump at 1; the run stops there: termination "event", status 0, the
    jump kept, t[-1] = 1.5.  One-state model.
    """
    traj = hybrid.simulate(up_and_down(events=[hybrid.Event("x - 0.5", terminal=2, name="half")]), 5.0,
                           **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "event" and traj.status == 0 and traj.success
    assert [jp.label for jp in traj.jumps] == ["turn"]
    assert len(records(traj, "half")) == 2
    assert traj.t[-1] == pytest.approx(1.5, abs=crossing_tol(1.0) + guard_tol(1.0))
    assert traj.final_mode == "b" and traj.final_state["x"] == pytest.approx(0.5, abs=1e-12)
