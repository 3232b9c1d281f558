"""Conformance: the event scenarios of scipy's ``solve_ivp`` test suite, as hybrid automata.

Source: scipy/scipy, scipy/integrate/_ivp/tests/test_ivp.py (read at commit 02196d45d72870340eacf3fbafd20ff597416a0a),
and scipy/integrate/_ivp/ivp.py (``find_active_events``, ``handle_events``, ``solve_event_equation``) of the
installed scipy 1.17.1 for the semantics.  The models are restated, not copied; each test names the scipy
test it follows and where its expected value comes from.

Record-only events (``hybrid.Event``), backward integration and ``first_step`` after a late jump are API
being built alongside this suite: tests that use them fail with AttributeError/TypeError/ModelError until
it lands.

scipy semantics these tests pin down (from ivp.py, confirmed by running scipy 1.17.1):

* direction: +1 = the event function goes from negative to positive *in the direction of integration*
  (backward runs included: ``find_active_events`` compares the value at the older step end with the newer);
* a function exactly 0 at t0 that then moves counts as a crossing at t0, in the direction it leaves zero
  (``g <= 0 and g_new >= 0``; brentq returns the bracket end ``t_old``);
* a zero exactly at the final time is a crossing at t_final; a terminal one there gives status 1;
* ``terminal = n`` stops at the n-th recorded crossing of that event;
* scipy records a zero that falls exactly on a step end twice (once for each step; measured: t_events
  [0.5, 0.5] for ``t - 0.5`` with steps of 0.125).  This suite expects it once (a crossing is one
  instant), as DifferentialEquations.jl does (see test_diffeq_callbacks.py).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_equal
from scipy.optimize import brentq

import hybrid
from conformance_util import (solver, ATOL, METHODS, RTOL, automaton, crossing_tol, locate_tol, mode, records,
                              scipy_error, state_tol, times)


# --- the rational system of test_ivp.py (fun_rational / sol_rational) ------------------------------------

RATIONAL_FLOW = {"y0": "y1/t", "y1": "y1*(y0 + 2*y1 - 1)/(t*(y0 - 1))"}
E1, E2, E3 = "y0 - y1**0.7", "y1**0.6 - y0", "t - 7.4"


def sol_rational(t):
    """The exact solution of the rational system: y0 = t/(t+10), y1 = 10 t/(t+10)^2 (test_ivp.py sol_rational)."""
    t = np.asarray(t, dtype=float)
    return np.array([t / (t + 10), 10 * t / (t + 10) ** 2])


def _e1(t):
    y0, y1 = sol_rational(t)
    return y0 - y1 ** 0.7


def _e2(t):
    y0, y1 = sol_rational(t)
    return y1 ** 0.6 - y0


# The crossings of e1 and e2 along the exact solution (scalar roots of closed-form functions of t).
T_E1 = brentq(_e1, 5.0, 6.0, xtol=1e-15)     # 5.5505757662...
T_E2 = brentq(_e2, 7.0, 8.0, xtol=1e-15)     # 7.5487766624...
RATE_E1 = (_e1(T_E1 + 1e-6) - _e1(T_E1 - 1e-6)) / 2e-6     # +0.0285
RATE_E2 = (_e2(T_E2 + 1e-6) - _e2(T_E2 - 1e-6)) / 2e-6     # -0.0277


def rational(events=(), t0=5.0):
    y0, y1 = sol_rational(t0)
    return automaton(["y0", "y1"], [mode("m", RATIONAL_FLOW)], x0={"y0": float(y0), "y1": float(y1)},
                     events=events if events else None)


def check_rational_record(rec, t_exact, rate, expr_value, direction):
    assert rec.direction == direction
    assert rec.j == 0 and rec.mode == "m"
    assert rec.t == pytest.approx(t_exact, abs=crossing_tol(rate, scale=0.5))
    # The recorded state is the state at the recorded instant: the event function vanishes there ...
    assert abs(expr_value(rec.state)) < 1e-12
    # ... and it is the exact solution there, to the state tolerance.
    assert_allclose([rec.state["y0"], rec.state["y1"]], sol_rational(rec.t), rtol=0, atol=state_tol(0.5))


def e1_of(state):
    return state["y0"] - state["y1"] ** 0.7


def e2_of(state):
    return state["y1"] ** 0.6 - state["y0"]


@pytest.mark.parametrize("method", METHODS)
def test_events_rational_both_directions(method):
    """scipy test_ivp.py::test_events, first block: two events of either direction on [5, 8].

    Expected (scipy): one crossing of e1 = y0 - y1^0.7 in (5.3, 5.7) and one of e2 = y1^0.6 - y0 in
    (7.3, 7.7), status 0.  Here also: the crossing times equal the roots of e1, e2 along the closed-form
    solution (T_E1 = 5.55058, T_E2 = 7.54878, found by brentq on sol_rational) to crossing_tol, e1 crosses
    upward (+1) and e2 downward (-1), and the event name defaults to the expression text.
    """
    model = rational([hybrid.Event(E1), hybrid.Event(E2)])
    traj = hybrid.simulate(model, (5.0, 8.0), **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final" and traj.status == 0 and traj.success
    (r1,), (r2,) = records(traj, E1), records(traj, E2)
    assert 5.3 < r1.t < 5.7 and 7.3 < r2.t < 7.7
    check_rational_record(r1, T_E1, RATE_E1, e1_of, +1)
    check_rational_record(r2, T_E2, RATE_E2, e2_of, -1)
    assert [r.name for r in traj.events] == [E1, E2]          # in the order met
    assert isinstance(r1, hybrid.EventRecord)


@pytest.mark.parametrize("direction", [+1, -1])
@pytest.mark.parametrize("method", METHODS)
def test_events_rational_direction_filter(method, direction):
    """scipy test_ivp.py::test_events, blocks two and three: ``event.direction = +1`` then ``-1``.

    Expected (scipy): with direction +1 only e1 is found (it rises through 0 at T_E1), e2 not; with -1
    only e2 (it falls through 0 at T_E2).
    """
    model = rational([hybrid.Event(E1, direction=direction, name="e1"),
                      hybrid.Event(E2, direction=direction, name="e2")])
    traj = hybrid.simulate(model, (5.0, 8.0), **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final"
    found, missing = (("e1", "e2") if direction > 0 else ("e2", "e1"))
    assert records(traj, missing) == []
    (rec,) = records(traj, found)
    if direction > 0:
        check_rational_record(rec, T_E1, RATE_E1, e1_of, +1)
    else:
        check_rational_record(rec, T_E2, RATE_E2, e2_of, -1)


@pytest.mark.parametrize("method", METHODS)
def test_events_rational_terminal(method):
    """scipy test_ivp.py::test_events, block four: a terminal event e3 = t - 7.4 with dense output.

    Expected (scipy): status 1 (here termination "event", status 0, success), e1 found once, e2 not
    (its root 7.5488 lies after 7.4), e3 once at 7.4; "termination by event doesn't break
    interpolants": the dense output on [5, 7.4] is the closed-form solution.  e3 depends on t only, so
    it is located to locate_tol; the dense output is compared to sol_rational to state_tol.
    """
    model = rational([hybrid.Event(E1, name="e1"), hybrid.Event(E2, name="e2"),
                      hybrid.Event(E3, terminal=True, name="e3")])
    traj = hybrid.simulate(model, (5.0, 8.0), **solver(method), rtol=RTOL, atol=ATOL, dense_output=True)
    assert traj.termination == "event" and traj.status == 0 and traj.success
    (r1,) = records(traj, "e1")
    check_rational_record(r1, T_E1, RATE_E1, e1_of, +1)
    assert records(traj, "e2") == []
    (r3,) = records(traj, "e3")
    assert r3.t == pytest.approx(7.4, abs=locate_tol(7.4)) and r3.direction == +1
    assert traj.t[-1] == pytest.approx(7.4, abs=locate_tol(7.4))
    assert_allclose([traj.final_state["y0"], traj.final_state["y1"]], sol_rational(7.4), atol=state_tol(0.5))
    for tc in np.linspace(5.0, traj.t[-1], 17):
        state = traj.at(tc)
        assert_allclose([state["y0"], state["y1"]], sol_rational(tc), atol=state_tol(0.5))


@pytest.mark.parametrize("direction", [0, -1, +1])
@pytest.mark.parametrize("method", METHODS)
def test_events_rational_backward(method, direction):
    """scipy test_ivp.py::test_events, "Test in backward direction": t_span [8, 5] from the exact y(8) = (4/9, 20/81).

    Expected (scipy): direction 0 finds both; direction -1 finds only e1 (integrating backward, e1 goes
    from positive to negative at T_E1); direction +1 finds only e2.  Directions are those of the
    integration order; the records come in the order met (e2 at 7.55 before e1 at 5.55); traj.t is
    non-increasing.  Times against the closed-form roots to crossing_tol.
    """
    model = rational([hybrid.Event(E1, direction=direction, name="e1"),
                      hybrid.Event(E2, direction=direction, name="e2")], t0=8.0)
    assert model.initial["state"]["y0"] == pytest.approx(4 / 9, abs=1e-15)
    traj = hybrid.simulate(model, (8.0, 5.0), **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final" and traj.t[0] == 8.0 and traj.t[-1] == 5.0
    assert np.all(np.diff(traj.t) <= 0)
    e1, e2 = records(traj, "e1"), records(traj, "e2")
    if direction in (0, -1):
        (r1,) = e1
        check_rational_record(r1, T_E1, -RATE_E1, e1_of, -1)
    else:
        assert e1 == []
    if direction in (0, +1):
        (r2,) = e2
        check_rational_record(r2, T_E2, -RATE_E2, e2_of, +1)
    else:
        assert e2 == []
    assert list(times(traj.events)) == sorted(times(traj.events), reverse=True)


@pytest.mark.parametrize("method", METHODS)
def test_events_rational_backward_terminal(method):
    """scipy test_ivp.py::test_events, last backward block: terminal e3 = t - 7.4 on [8, 5].

    Expected (scipy): e1 not found (it lies beyond 7.4 going backward), e2 once (7.5488 is met first),
    e3 once at 7.4 (it goes from + to - backward: direction -1); the dense output on [7.4, 8] is the
    closed form.
    """
    model = rational([hybrid.Event(E1, name="e1"), hybrid.Event(E2, name="e2"),
                      hybrid.Event(E3, terminal=True, name="e3")], t0=8.0)
    traj = hybrid.simulate(model, (8.0, 5.0), **solver(method), rtol=RTOL, atol=ATOL, dense_output=True)
    assert traj.termination == "event" and traj.success
    assert records(traj, "e1") == []
    (r2,) = records(traj, "e2")
    check_rational_record(r2, T_E2, -RATE_E2, e2_of, +1)
    (r3,) = records(traj, "e3")
    assert r3.t == pytest.approx(7.4, abs=locate_tol(7.4)) and r3.direction == -1
    assert traj.t[-1] == pytest.approx(7.4, abs=locate_tol(7.4))
    for tc in np.linspace(traj.t[-1], 8.0, 9):
        state = traj.at(tc)
        assert_allclose([state["y0"], state["y1"]], sol_rational(tc), atol=state_tol(0.5))


# --- terminal counts on the harmonic oscillator (_get_harmonic_oscillator) --------------------------------

def oscillator(event):
    return automaton(["x", "v"], [mode("m", {"x": "v", "v": "-x"})], x0={"x": 1.0, "v": 0.0}, events=[event])


@pytest.mark.parametrize("n_events", [3, 4])
@pytest.mark.parametrize("method", METHODS)
def test_event_terminal_integer(method, n_events):
    """scipy test_ivp.py::test_event_terminal_integer: ``event.terminal = n`` on x'' = -x, x(0) = 1.

    Expected (scipy): exactly n crossings of x, at which |x| <= 1e-14.  Here also the closed form
    x = cos t: the k-th zero is (2k - 1) pi/2 (to crossing_tol with rate |x'| = 1), directions alternate
    -1, +1, ..., and the run stops at the n-th (termination "event").  The |x| bound: brentq's
    4 eps (1 + t) in t times |x'| = 1, i.e. locate_tol(t).
    """
    traj = hybrid.simulate(oscillator(hybrid.Event("x", terminal=n_events)), (0.0, 100.0), **solver(method),
                           rtol=RTOL, atol=ATOL)
    assert traj.termination == "event" and traj.status == 0
    recs = records(traj, "x")
    assert len(recs) == n_events
    exact = (2 * np.arange(1, n_events + 1) - 1) * np.pi / 2
    assert_allclose(times(recs), exact, rtol=0, atol=crossing_tol(1.0))
    assert [r.direction for r in recs] == [(-1) ** (k + 1) for k in range(n_events)]
    for r in recs:
        assert abs(r.state["x"]) <= locate_tol(r.t)
    assert traj.t[-1] == recs[-1].t


@pytest.mark.parametrize("method", METHODS)
def test_event_terminal_values(method):
    """scipy test_ivp.py::test_event_terminal_iv: terminal None/0 is "not terminal"; -1 and 3.5 are errors.

    Expected (scipy): terminal=None and terminal=0 give the same crossings (all 32 zeros of cos t in
    (0, 100)); negative or non-integer terminal raises ValueError.  Here: terminal=False and terminal=0
    run to t_final with 32 records ((2k-1) pi/2 < 100 for k <= 32); terminal=True equals terminal=1;
    terminal=-1 and 3.5 raise ValueError (ModelError is one), at construction or at simulate.
    """
    opts = dict(**solver(method), rtol=1e-8, atol=1e-10)
    plain = hybrid.simulate(oscillator(hybrid.Event("x", terminal=False)), (0.0, 100.0), **opts)
    zero = hybrid.simulate(oscillator(hybrid.Event("x", terminal=0)), (0.0, 100.0), **opts)
    assert plain.termination == zero.termination == "t_final"
    assert len(records(plain, "x")) == len(records(zero, "x")) == 32
    assert_allclose(times(records(plain, "x")), times(records(zero, "x")))
    one = hybrid.simulate(oscillator(hybrid.Event("x", terminal=1)), (0.0, 100.0), **opts)
    true = hybrid.simulate(oscillator(hybrid.Event("x", terminal=True)), (0.0, 100.0), **opts)
    assert len(records(one, "x")) == len(records(true, "x")) == 1
    assert one.t[-1] == true.t[-1]
    for bad in (-1, 3.5):
        with pytest.raises(ValueError):
            hybrid.simulate(oscillator(hybrid.Event("x", terminal=bad)), (0.0, 100.0), **opts)


# --- max_step, first_step, t_eval, no integration ---------------------------------------------------------

@pytest.mark.parametrize("t_span", [(5.0, 9.0), (5.0, 1.0)], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_max_step(method, t_span):
    """scipy test_ivp.py::test_max_step: max_step=0.5 on the rational system, t_span [5, 9] and [5, 1].

    Expected (scipy): t[0] = t0, t[-1] = t_final, every |step| <= 0.5 + 1e-15, success, and the samples
    and the dense output within compute_error < 5 of sol_rational at rtol=1e-3, atol=1e-6 (scipy's own
    criterion, with scipy's tolerances); the dense output reproduces the samples to 1e-15.
    """
    rtol, atol = 1e-3, 1e-6
    traj = hybrid.simulate(rational(), t_span, **solver(method), rtol=rtol, atol=atol, max_step=0.5,
                           dense_output=True)
    assert traj.t[0] == t_span[0] and traj.t[-1] == t_span[1]
    assert np.all(np.abs(np.diff(traj.t)) <= 0.5 + 1e-15)
    assert traj.success and traj.status == 0 and traj.termination == "t_final"
    assert np.all(scipy_error(traj.x.T, sol_rational(traj.t), rtol, atol) < 5)
    tc = np.linspace(*t_span)
    dense = np.array([[traj.at(t)["y0"], traj.at(t)["y1"]] for t in tc]).T
    assert np.all(scipy_error(dense, sol_rational(tc), rtol, atol) < 5)
    for i in range(len(traj.t)):
        assert_allclose([traj.at(traj.t[i])["y0"], traj.at(traj.t[i])["y1"]], traj.x[i], rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("t_span", [(5.0, 9.0), (5.0, 1.0)], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_first_step(method, t_span):
    """scipy test_ivp.py::test_first_step: first_step=0.1, max_step=0.5 on the rational system.

    Expected (scipy): |t[1] - 5| = 0.1 (allclose), t[0] = t0, t[-1] = t_final, and the accuracy criterion
    of test_max_step.  A negative first_step is a ValueError in scipy (and here).  (scipy also rejects a
    first_step longer than the span when a stepper is built directly; simulate's handling of that is left
    open here, since brief item 3 asks it to cope with a first_step longer than what a late jump leaves.)
    """
    rtol, atol = 1e-3, 1e-6
    traj = hybrid.simulate(rational(), t_span, **solver(method), rtol=rtol, atol=atol, max_step=0.5,
                           first_step=0.1)
    assert traj.t[0] == t_span[0] and traj.t[-1] == t_span[1]
    assert_allclose(abs(traj.t[1] - 5.0), 0.1)
    assert traj.success and traj.termination == "t_final"
    assert np.all(scipy_error(traj.x.T, sol_rational(traj.t), rtol, atol) < 5)
    with pytest.raises(ValueError):
        hybrid.simulate(rational(), t_span, **solver(method), first_step=-1.0)


def late_timer(guard):
    """x' = 1 and a time guard: one jump, a -> b, x := x + 10."""
    return automaton(["x"], [mode("a", {"x": "1"}), mode("b", {"x": "1"})],
                     [hybrid.Transition("a", "b", guard, {"x": "x + 10"}, label="late")], x0={"x": 0.0})


@pytest.mark.parametrize("option", ["first_step", "max_step", "both"])
@pytest.mark.parametrize("method", METHODS)
def test_first_step_when_a_jump_lands_near_t_final(method, option):
    """Brief item 3, after scipy test_ivp.py::test_first_step (scipy rejects first_step > |t_bound - t0|).

    A jump at t = 0.95 leaves 0.05 of the span, less than first_step = 0.1: the flow after the jump must
    run (the option clipped to what is left), not fail with "first_step exceeds bounds".  One-state
    model.  Expected (closed form): one jump at 0.95 (a time guard: locate_tol), x(1) = 1 + 10.
    """
    opts = {"first_step": {"first_step": 0.1}, "max_step": {"max_step": 0.1},
            "both": {"first_step": 0.1, "max_step": 0.1}}[option]
    traj = hybrid.simulate(late_timer("t >= 0.95"), 1.0, **solver(method), rtol=RTOL, atol=ATOL, **opts)
    assert traj.termination == "t_final" and traj.t[-1] == 1.0
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(0.95, abs=locate_tol(1.0))
    assert traj.final_state["x"] == pytest.approx(11.0, abs=state_tol(11.0))


@pytest.mark.parametrize("method", METHODS)
def test_first_step_when_a_jump_lands_near_t_final_backward(method):
    """Brief items 1 and 3: the same as the forward case, integrating from t0 = 1 back to 0.

    The guard t <= 0.05 first holds, going backward, at t = 0.05, leaving 0.05 < first_step = 0.1.
    Expected (closed form): x' = 1 backward from x(1) = 0 gives x(0.05) = -0.95, then x := x + 10,
    x(0) = 9.05 - 0.05 = 9.0.
    """
    traj = hybrid.simulate(late_timer("t <= 0.05"), (1.0, 0.0), **solver(method), rtol=RTOL, atol=ATOL, first_step=0.1)
    assert traj.termination == "t_final" and traj.t[-1] == 0.0
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(0.05, abs=locate_tol(1.0))
    assert jump.pre["x"] == pytest.approx(-0.95, abs=state_tol(1.0))
    assert traj.final_state["x"] == pytest.approx(9.0, abs=state_tol(10.0))


T_EVAL_CASES = [
    ((5.0, 9.0), list(np.linspace(5, 9, 10))),
    ((5.0, 1.0), list(np.linspace(5, 1, 10))),
    ((5.0, 9.0), [5, 5.01, 7, 8, 8.01, 9]),
    ((5.0, 1.0), [5, 4.99, 3, 1.5, 1.1, 1.01, 1]),
    ((5.0, 9.0), [5.01, 7, 8, 8.01]),
    ((5.0, 1.0), [4.99, 3, 1.5, 1.1, 1.01]),
]


@pytest.mark.parametrize("t_span,t_eval", T_EVAL_CASES,
                         ids=["linspace", "linspace-back", "ends", "ends-back", "inner", "inner-back"])
@pytest.mark.parametrize("method", METHODS)
def test_t_eval(method, t_span, t_eval):
    """scipy test_ivp.py::test_t_eval: t_eval forward and backward, with and without the end points.

    Expected (scipy): res.t equals t_eval exactly (assert_equal), success, compute_error < 5 at
    rtol=1e-3, atol=1e-6.  One deliberate difference: a hybrid trajectory always starts with its
    initial sample (t0, j = 0), as HyEQ's solutions do, so when t_eval leaves out t0 the samples are
    t0 followed by the t_eval points (docs/semantics.md, "The hybrid time domain"); between jumps
    they are the t_eval points and nothing else.
    """
    rtol, atol = 1e-3, 1e-6
    traj = hybrid.simulate(rational(), t_span, **solver(method), rtol=rtol, atol=atol, t_eval=t_eval)
    expected = np.asarray(t_eval, dtype=float)
    if expected[0] != t_span[0]:
        expected = np.concatenate([[t_span[0]], expected])
    assert_equal(traj.t, expected)
    assert traj.success and traj.termination == "t_final"
    assert np.all(scipy_error(traj.x.T, sol_rational(traj.t), rtol, atol) < 5)


@pytest.mark.parametrize("method", METHODS)
def test_t_eval_outside_span_is_an_error(method):
    """scipy test_ivp.py::test_t_eval, last lines: t_eval = [4, 6] outside [5, 9] raises ValueError."""
    with pytest.raises(ValueError):
        hybrid.simulate(rational(), (5.0, 9.0), **solver(method), t_eval=[4.0, 6.0])


@pytest.mark.parametrize("method", METHODS)
def test_t_eval_early_event(method):
    """scipy test_ivp.py::test_t_eval_early_event: a terminal event t - 7 before the first t_eval point 7.5.

    Expected (scipy): success, terminated by the event, t_events[0] == [7] exactly (a linear function of t:
    here to locate_tol), and no sample of t_eval (all >= 7.5) in the result.
    """
    traj = hybrid.simulate(rational([hybrid.Event("t - 7", terminal=True)]), (5.0, 9.0), **solver(method),
                           rtol=1e-3, atol=1e-6, t_eval=np.linspace(7.5, 9, 16))
    assert traj.success and traj.termination == "event"
    (rec,) = records(traj, "t - 7")
    assert rec.t == pytest.approx(7.0, abs=locate_tol(7.0))
    assert np.all(traj.t <= 7.0 + locate_tol(7.0))


@pytest.mark.parametrize("method", METHODS)
def test_no_integration(method):
    """scipy test_ivp.py::test_no_integration and ::test_zero_interval: t_span [4, 4].

    Expected (scipy): the solution at 4 is y0 = [2, 3] exactly; (0, 0) with y' = 2y keeps y = 1.
    Here: termination "t_final", the final state and traj.at(4) are x0 exactly.
    """
    model = automaton(["a", "b"], [mode("m", {"a": "-a", "b": "-b"})], x0={"a": 2.0, "b": 3.0})
    traj = hybrid.simulate(model, (4.0, 4.0), **solver(method), dense_output=True)
    assert traj.termination == "t_final" and traj.success
    assert traj.final_state == {"a": 2.0, "b": 3.0}
    assert traj.at(4.0) == {"a": 2.0, "b": 3.0}
    grow = automaton(["y"], [mode("m", {"y": "2*y"})], x0={"y": 1.0})
    assert hybrid.simulate(grow, (0.0, 0.0), **solver(method)).final_state["y"] == 1.0


@pytest.mark.parametrize("method", METHODS)
def test_integration_zero_rhs(method):
    """scipy test_ivp.py::test_integration_zero_rhs: y' = 0 for three states on [0, 10].

    Expected (scipy): success, status 0, y == 1 everywhere (rtol 1e-15).
    """
    model = automaton(["a", "b", "c"], [mode("m", {"a": "0", "b": "0", "c": "0"})],
                      x0={"a": 1.0, "b": 1.0, "c": 1.0})
    traj = hybrid.simulate(model, 10.0, **solver(method))
    assert traj.success and traj.status == 0 and traj.t[-1] == 10.0
    assert_allclose(traj.x, 1.0, rtol=1e-15)


# --- event placement -------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_duplicate_timestamps_cannon(method):
    """scipy test_ivp.py::test_duplicate_timestamps: an upward cannon y' = v, v' = -9.80665, y(0) = 0, v(0) = 0.01.

    The terminal event ``y`` has direction -1; scipy integrates on [0, inf) with max_step =
    0.05*0.001/9.80665 and dense output (the regression: an event root equal to a step end duplicated a
    time stamp and broke OdeSolution).  Here t_final = 1 (simulate wants a finite span).
    Expected: scipy's t_event 0.00203943 (rtol 1e-5) and y_event (0, -0.01) (atol 1e-9); the closed
    form is t = 2 v0/g = 0.0020394324...  The function y is 0 at t0 and rises: a +1 crossing at t0, which
    direction -1 filters out.  No sample time repeats (there is no jump), and the dense output is the
    parabola.
    """
    g, v0 = 9.80665, 0.01
    model = automaton(["y", "v"], [mode("m", {"y": "v", "v": f"-{g}"})], x0={"y": 0.0, "v": v0},
                      events=[hybrid.Event("y", direction=-1, terminal=True)])
    traj = hybrid.simulate(model, 1.0, **solver(method), rtol=RTOL, atol=ATOL, max_step=0.05 * 0.001 / g,
                           dense_output=True)
    assert traj.termination == "event" and traj.success
    (rec,) = records(traj, "y")
    assert_allclose(rec.t, 0.00203943, rtol=1e-5)
    assert rec.t == pytest.approx(2 * v0 / g, abs=crossing_tol(v0, scale=v0))
    assert_allclose([rec.state["y"], rec.state["v"]], [0.0, -v0], atol=1e-9)
    assert rec.direction == -1
    assert np.all(np.diff(traj.t) > 0)
    t = 0.001
    assert traj.at(t)["y"] == pytest.approx(v0 * t - g * t * t / 2, abs=state_tol(v0 * t))


@pytest.mark.parametrize("flow,direction,expected", [
    ("1", 0, [+1]), ("1", +1, [+1]), ("1", -1, []),
    ("-1", 0, [-1]), ("-1", -1, [-1]), ("-1", +1, []),
])
@pytest.mark.parametrize("method", METHODS)
def test_event_zero_at_t0(method, flow, direction, expected):
    """Semantics of scipy's find_active_events (scipy/integrate/_ivp/ivp.py): an event exactly 0 at t0.

    ``up = (g <= 0) & (g_new >= 0)`` over the first step, and brentq returns the bracket end t_old = t0,
    so an event that is 0 at t0 and moves away is recorded at t0 in the direction it leaves 0, if the
    event's direction admits it.  Measured with scipy 1.17.1, y' = 1, y(0) = 0, event y: t_events [0.]
    for direction 0 and +1, [] for -1.  DifferentialEquations.jl agrees after SciML/OrdinaryDiffEq.jl#2689
    ("the callback should trigger and appropriately detect the direction of the crossing").
    One-state model; x = 0 at t0 exactly.
    """
    model = automaton(["x"], [mode("m", {"x": flow})], x0={"x": 0.0},
                      events=[hybrid.Event("x", direction=direction)])
    traj = hybrid.simulate(model, 1.0, **solver(method), rtol=RTOL, atol=ATOL)
    recs = records(traj, "x")
    assert [r.direction for r in recs] == expected
    for r in recs:
        assert r.t == 0.0 and r.j == 0 and r.state == {"x": 0.0}


@pytest.mark.parametrize("terminal", [False, True])
@pytest.mark.parametrize("method", METHODS)
def test_event_at_final_time(method, terminal):
    """Semantics of scipy's solve_ivp: an event whose zero is exactly t_final.

    The last step ends at t_bound, where g_new = 0: ``g < 0 <= g_new`` makes it active, brentq returns
    the bracket end.  Measured (scipy 1.17.1, y' = 1 on [0, 1], event t - 1): t_events [1.], status 0;
    with terminal=True status 1 ("A termination event occurred").  Here: one record at t = 1, direction
    +1, and termination "event" when terminal, "t_final" otherwise.  One-state model (x' = -x).
    """
    model = automaton(["x"], [mode("m", {"x": "-x"})], x0={"x": 1.0},
                      events=[hybrid.Event("t - 1", terminal=terminal)])
    traj = hybrid.simulate(model, 1.0, **solver(method), rtol=RTOL, atol=ATOL)
    (rec,) = records(traj, "t - 1")
    assert rec.t == pytest.approx(1.0, abs=locate_tol(1.0)) and rec.direction == +1
    assert rec.state["x"] == pytest.approx(math.exp(-1.0), abs=state_tol(1.0))
    assert traj.termination == ("event" if terminal else "t_final")
    assert traj.t[-1] == pytest.approx(1.0, abs=locate_tol(1.0))


@pytest.mark.parametrize("method", METHODS)
def test_args_events_with_directions(method):
    """scipy test_ivp.py::test_args: x' = -w y, y' = w x, z' = k z (1 - z), w = 2, k = 4, on [0, 10].

    Events: x with direction -1, y with direction +1, z - zfinal terminal (zfinal = 0.99), with
    z0 = e^{-kT} / ((1 - zf)/zf + e^{-kT}) chosen so that z(T) = zf at T = 5.  Expected (scipy and closed
    form x = sin 2t, y = -cos 2t, z logistic): x falls through 0 at pi/2 and 3pi/2, y rises through 0
    at pi/4 and 5pi/4, the run stops at 5.  (x = 0 at t0 rises: a +1 crossing there, filtered by
    direction -1.)  atol = 1e-16 (scipy used 1e-13 with Radau) so that z ~ 2e-7 is controlled
    relatively; times to crossing_tol with rates |x'| = |y'| = 2 and z' = 4 (0.99)(0.01).
    At the x events y = 1, at the y events x = 1 (scipy checks these too).
    """
    omega, k, tf, zf = 2.0, 4.0, 5.0, 0.99
    z0 = math.exp(-k * tf) / ((1 - zf) / zf + math.exp(-k * tf))
    model = automaton(["x", "y", "z"], [mode("m", {"x": "-omega*y", "y": "omega*x", "z": "k*z*(1 - z)"})],
                      x0={"x": 0.0, "y": -1.0, "z": z0}, params={"omega": omega, "k": k, "zfinal": zf},
                      events=[hybrid.Event("x", direction=-1, name="x0decreasing"),
                              hybrid.Event("y", direction=+1, name="y0increasing"),
                              hybrid.Event("z - zfinal", terminal=True, name="zfinal")])
    atol = 1e-16
    traj = hybrid.simulate(model, (0.0, 2 * tf), **solver(method), rtol=RTOL, atol=atol)
    assert traj.termination == "event"
    xe, ye, ze = records(traj, "x0decreasing"), records(traj, "y0increasing"), records(traj, "zfinal")
    assert_allclose(times(xe), [0.5 * np.pi, 1.5 * np.pi], rtol=0, atol=crossing_tol(omega, atol=atol))
    assert_allclose(times(ye), [0.25 * np.pi, 1.25 * np.pi], rtol=0, atol=crossing_tol(omega, atol=atol))
    assert_allclose(times(ze), [tf], rtol=0, atol=crossing_tol(k * zf * (1 - zf), scale=zf, atol=atol))
    assert all(r.direction == -1 for r in xe) and all(r.direction == +1 for r in ye)
    assert_allclose([r.state["y"] for r in xe], 1.0, atol=state_tol(1.0, atol=atol))
    assert_allclose([r.state["x"] for r in ye], 1.0, atol=state_tol(1.0, atol=atol))
    assert traj.t[-1] == ze[0].t


@pytest.mark.parametrize("method", METHODS)
def test_event_dense_output_one_state(method):
    """scipy test_ivp.py::test_event_dense_output_LSODA: y' = y (t - 2), y(-2) = 0.05 on [-2, 2]; one state.

    scipy's options: first_step 1e-3, max_step 1, rtol 1e-3, atol 1e-6, event y - 2.02e-5, dense output.
    Expected (scipy): t[0] = -2, t[-1] = 2, |t[1] - t0| = first_step, success, and, for LSODA (the method
    scipy's test runs), compute_error < 5 at the samples and on the dense output, against the closed
    form y = exp(t^2/2 - 2t + ln 0.05 - 6).  (The accuracy criterion is scipy's for LSODA only: with
    the same options scipy's own RK23 reaches compute_error 5.15, measured with solve_ivp.  The first
    step of 1e-3 is accepted by all six of scipy's steppers here, measured.)
    Added: the event's one crossing, downward, at the closed-form root t* = 2 - sqrt(4 + 2 (6 + L)),
    L = ln(2.02e-5/0.05) (t* = 1.3903...), checked in a second run at rtol 1e-10, atol 1e-14 to
    crossing_tol with scale y* = 2.02e-5 and rate |y'(t*)| = y* (2 - t*).
    """
    def exact(t):
        return np.exp(np.asarray(t) ** 2 / 2 - 2 * np.asarray(t) + np.log(0.05) - 6)

    model = automaton(["y"], [mode("m", {"y": "y*(t - 2)"})], x0={"y": 0.05},
                      events=[hybrid.Event("y - 2.02e-5", name="low")])
    rtol, atol = 1e-3, 1e-6
    traj = hybrid.simulate(model, (-2.0, 2.0), **solver(method), rtol=rtol, atol=atol, first_step=1e-3,
                           max_step=1.0, dense_output=True)
    assert traj.t[0] == -2.0 and traj.t[-1] == 2.0 and traj.success
    assert_allclose(abs(traj.t[1] - traj.t[0]), 1e-3)
    if method == "LSODA":
        assert np.all(scipy_error(traj.x.T, exact(traj.t)[None, :], rtol, atol) < 5)
        tc = np.linspace(-2, 2)
        assert np.all(scipy_error(np.array([[traj.at(t)["y"] for t in tc]]), exact(tc)[None, :], rtol, atol) < 5)
    L = math.log(2.02e-5 / 0.05)
    t_star = 2 - math.sqrt(4 + 2 * (6 + L))
    fine = hybrid.simulate(model, (-2.0, 2.0), **solver(method), rtol=RTOL, atol=1e-14, max_step=1.0)
    (rec,) = records(fine, "low")
    assert rec.direction == -1
    assert rec.t == pytest.approx(t_star, abs=crossing_tol(2.02e-5 * (2 - t_star), scale=2.02e-5, atol=1e-14))


@pytest.mark.parametrize("method", METHODS)
def test_callable_events_at_fixed_times(method):
    """scipy test_ivp.py::test_callable_events: events t - 1 and t - 1.5 on fun_linear, max_step 0.1.

    Expected (scipy): t_events [[1.0], [1.5]]; here to locate_tol (functions of t only), each once, and
    the recorded state equals the closed form sol_linear: y0 = -5 sin 2t, y1 = 2 cos 2t + sin 2t.
    """
    model = automaton(["y0", "y1"], [mode("m", {"y0": "-y0 - 5*y1", "y1": "y0 + y1"})],
                      x0={"y0": 0.0, "y1": 2.0},
                      events=[hybrid.Event("t - 1", name="one"), hybrid.Event("t - 1.5", name="one and a half")])
    traj = hybrid.simulate(model, (0.0, 2.0), **solver(method), rtol=RTOL, atol=ATOL, max_step=0.1)
    (r1,), (r2,) = records(traj, "one"), records(traj, "one and a half")
    assert r1.t == pytest.approx(1.0, abs=locate_tol(1.0)) and r2.t == pytest.approx(1.5, abs=locate_tol(1.5))
    for r in (r1, r2):
        assert_allclose([r.state["y0"], r.state["y1"]],
                        [-5 * math.sin(2 * r.t), 2 * math.cos(2 * r.t) + math.sin(2 * r.t)], atol=state_tol(5.0))
    assert [r.name for r in traj.events] == ["one", "one and a half"]


@pytest.mark.parametrize("method", METHODS)
def test_hidden_roots_of_a_cubic(method):
    """scipy/scipy#9228 ("events in scipy.integrate.solve_ivp do not behave as expected"): y' = 3t^2 + 12t - 4.

    y(-8) = -120 on (-8, 4), event y.  The solution y = (t + 6)(t + 2)(t - 2) has three roots; solve_ivp
    reports only -6 because its steps jump over the other two (no sign change at step ends).  The
    simulator's in-step check is exact for a cubic in t (docs/semantics.md, "Finding crossings inside a
    solver step"), so all three must be found: -6 (+1), -2 (-1), 2 (+1), to crossing_tol with scale 120
    and the rates |y'| = 32, 16, 32.  One-state model with a negative t0.
    """
    model = automaton(["y"], [mode("m", {"y": "3*t**2 + 12*t - 4"})], x0={"y": -120.0},
                      events=[hybrid.Event("y")])
    traj = hybrid.simulate(model, (-8.0, 4.0), **solver(method), rtol=RTOL, atol=ATOL)
    recs = records(traj, "y")
    assert [r.direction for r in recs] == [+1, -1, +1]
    for r, root, rate in zip(recs, (-6.0, -2.0, 2.0), (32.0, 16.0, 32.0)):
        assert r.t == pytest.approx(root, abs=crossing_tol(rate, scale=120.0))
