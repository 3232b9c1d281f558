"""Conformance: DifferentialEquations.jl's callback (event) test scenarios, as hybrid automata.

Sources (read, restated, not copied; each test names its own):

* SciML/OrdinaryDiffEq.jl test/Integrators_I/ode_event_tests.jl (backward-in-time ContinuousCallback,
  bouncing ball with affect_neg! only, terminate!, "hits values on the steps", #3594 crossing
  directions, #3627 condition stuck at zero, #1528 upcrossing-only termination),
* SciML/OrdinaryDiffEq.jl test/Integrators_I/event_detection_tests.jl (long bouncing ball, ball in a box
  with a VectorContinuousCallback),
* SciML/OrdinaryDiffEq.jl test/Integrators_I/event_repeat_tests.jl (ulp-sized steps),
* SciML/DiffEqBase.jl test/downstream/callback_detection.jl (successive events in one step, forward and
  backward; the same event's roots on exact step ends; #1231, #1268),
* SciML/DiffEqCallbacks.jl test/crossing_tests.jl (CrossingCallback: exact zeros, backward, a state
  crossing that starts on zero, touches, pauses and jumps of a piecewise function),
* SciML/DiffEqBase.jl src/callbacks.jl (``determine_event_occurance``: up/down-crossings, interp_points),
  SciML/DiffEqBase.jl#271 (two roots on consecutive step ends), SciML/DifferentialEquations.jl#215
  (an event on a fixed step end), SciML/OrdinaryDiffEq.jl#2689 (condition zero at t0).

The mapping: a ContinuousCallback whose affect! changes the state is a transition (guard = where the
condition is crossed, in the crossing direction; reset = the affect); one that only observes or calls
``terminate!`` is a record-only ``hybrid.Event`` (``terminal=True``).  ``affect!`` = upcrossing
(direction +1), ``affect_neg!`` = downcrossing (direction -1), ``nothing`` for one of them = that direction
is ignored.  DiffEq's fixed ``dt`` is imitated with ``first_step = max_step = dt`` on flows whose exact
solution the steppers reproduce without error estimate (x' = 1), so that the step ends are exactly the
multiples of dt (checked with scipy's own steppers: every method steps 0.1, 0.2, 0.30000000000000004, ...).

DiffEq semantics found (src/callbacks.jl): a crossing is ``prev_sign * next_sign <= 0`` with prev_sign
nonzero, prev/next in integration order (so directions are those of the integration, also backward);
right after an event the previous sign is taken from the condition slightly later, so a root on a step
end is counted once, not twice (scipy counts it twice, see test_scipy_events.py).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hybrid
from conformance_util import (solver, ATOL, EPS, METHODS, RTOL, automaton, crossing_tol, guard_tol, locate_tol, mode, records,
                              relation_tol, state_tol, times)


# --- backward-in-time ContinuousCallback (ode_event_tests.jl, first blocks) --------------------------------

BDF_BACKWARD = pytest.mark.xfail(
    strict=True, reason="scipy's BDF itself is 1.85e-4 (1.39e-8 relative, 139 rtol) off x(-10) here, beyond the "
                        "k = 100 allowance: measured with solve_ivp run in two pieces around the jump")


@pytest.mark.parametrize("backward", [False, True], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_time_callback_forward_and_backward(method, backward, request):
    """SciML/OrdinaryDiffEq.jl test/Integrators_I/ode_event_tests.jl, first four callbacks (Continuous and Vector).

    Forward: u' = -u + sin t on (0, 10), u(0) = 1, condition t - 2.95, affect u += 2.
    Backward: u' = -u + sin(-t) on (0, -10), condition -t - 2.95 (root t = -2.95), affect u += 2.
    DiffEq checks sol(2.95, right) = sol(2.95, left) + 2.  One-state model; the callback is a transition
    with the time guard t >= 2.95 (backward: t <= -2.95), reset x := x + 2, which must fire once: after
    the jump its guard stays true, and it is held back until seen false (docs/semantics.md).
    Closed forms (variation of constants):
    forward  x = 1.5 e^{-t} + (sin t - cos t)/2, after the jump C = 1.5 + 2 e^{2.95};
    backward x = 0.5 e^{-t} + (cos t - sin t)/2, after the jump C = 0.5 + 2 e^{-2.95} (x(-10) ~ 1.1e4).
    Jump time to locate_tol (a time guard), states to state_tol.  BDF backward is an expected failure of
    the final-state check: scipy's own BDF misses x(-10) by 1.39e-8 relative (see BDF_BACKWARD).
    """
    if backward and method == "BDF":
        request.applymarker(BDF_BACKWARD)
    if backward:
        flow, guard, t_span, t_jump = "-x + sin(-t)", "t <= -2.95", (0.0, -10.0), -2.95
        c0, c1 = 0.5, 0.5 + 2 * math.exp(-2.95)

        def part(t):
            return (math.cos(t) - math.sin(t)) / 2
    else:
        flow, guard, t_span, t_jump = "-x + sin(t)", "t >= 2.95", (0.0, 10.0), 2.95
        c0, c1 = 1.5, 1.5 + 2 * math.exp(2.95)

        def part(t):
            return (math.sin(t) - math.cos(t)) / 2
    model = automaton(["x"], [mode("m", {"x": flow})],
                      [hybrid.Transition("m", "m", guard, {"x": "x + 2"}, label="kick")], x0={"x": 1.0})
    traj = hybrid.simulate(model, t_span, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final" and traj.t[-1] == t_span[1]
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(t_jump, abs=locate_tol(t_jump))
    assert jump.post["x"] - jump.pre["x"] == pytest.approx(2.0, abs=1e-14)
    assert jump.pre["x"] == pytest.approx(c0 * math.exp(-t_jump) + part(t_jump), abs=state_tol(10.0))
    final = c1 * math.exp(-t_span[1]) + part(t_span[1])
    assert traj.final_state["x"] == pytest.approx(final, abs=state_tol(final))


# --- bouncing balls -----------------------------------------------------------------------------------------

G = 9.81
H = 50.0
T1 = math.sqrt(2 * H / G)      # first impact of a ball dropped from 50 m


def falling(transitions=(), events=None, modes=None, g=G, h=H):
    return automaton(["x", "v"], modes or [mode("fly", {"x": "v", "v": "-g"})], transitions,
                     x0={"x": h, "v": 0.0}, params={"g": g}, events=events)


def bounce(e="1"):
    return hybrid.Transition("fly", "fly", "x <= 0 and v < 0", {"v": f"-{e}*v"}, label="bounce")


@pytest.mark.parametrize("method", METHODS)
def test_bouncing_ball_affect_neg_only(method):
    """SciML/OrdinaryDiffEq.jl test/Integrators_I/ode_event_tests.jl: ContinuousCallback(u[1], nothing, affect_neg!).

    u'' = -9.81 from u = 50 at rest on (0, 15); only the downcrossing of u reverses the velocity (the
    guard x <= 0 and v < 0).  DiffEq checks at the callback time t: two samples at t (saveat = t gives
    count == 2), sol(t, right)[2] > 0 > sol(t, left)[2].  Closed form (elastic): impacts at T1 = sqrt(2h/g)
    and 3 T1 (5 T1 = 15.97 > 15), to crossing_tol with rate |v| = g T1 = 31.3 and scale 50; here
    traj.at(t, j) gives the left (j = 0) and right (j = 1) limits.
    """
    traj = hybrid.simulate(falling([bounce()]), 15.0, **solver(method), rtol=RTOL, atol=ATOL, dense_output=True)
    assert [jp.label for jp in traj.jumps] == ["bounce", "bounce"]
    assert_allclose(times(traj.jumps), [T1, 3 * T1], rtol=0, atol=crossing_tol(G * T1, scale=H))
    t = traj.jumps[0].t
    assert np.count_nonzero(traj.t == t) == 2
    assert traj.at(t, j=0)["v"] < 0 < traj.at(t, j=1)["v"]
    for jp in traj.jumps:
        assert jp.post["v"] == -jp.pre["v"] and abs(jp.pre["x"]) <= relation_tol(G * T1, 0.0, jp.t)


@pytest.mark.parametrize("method", METHODS)
def test_terminate_at_first_ground_contact(method):
    """SciML/OrdinaryDiffEq.jl ode_event_tests.jl, terminate_callback on (0, Inf): ContinuousCallback(u[1], terminate!).

    Expected (DiffEq): retcode Terminated, u[end][1] < 3e-12, t[end] ~ sqrt(50*2/9.81).  Here a terminal
    record-only event "x" with direction -1 (the downcrossing; no upcrossing ever happens), t_final = 100:
    termination "event", t[-1] = T1 to crossing_tol (rate g T1, scale 50), |x| < 3e-12 (DiffEq's bound).
    The same event with direction +1 (affect! given, affect_neg! nothing) never fires: the ball falls
    to t_final.
    """
    down = hybrid.simulate(falling(events=[hybrid.Event("x", direction=-1, terminal=True)]), 100.0,
                           **solver(method), rtol=RTOL, atol=ATOL)
    assert down.termination == "event" and down.success
    assert down.t[-1] == pytest.approx(T1, abs=crossing_tol(G * T1, scale=H))
    assert abs(down.final_state["x"]) < 3e-12
    (rec,) = records(down, "x")
    assert rec.direction == -1 and rec.t == down.t[-1]
    up = hybrid.simulate(falling(events=[hybrid.Event("x", direction=+1, terminal=True)]), 5.0,
                         **solver(method), rtol=RTOL, atol=ATOL)
    assert up.termination == "t_final" and records(up, "x") == []


@pytest.mark.parametrize("method", METHODS)
def test_bounce_then_stop_after_3_5_seconds(method):
    """SciML/OrdinaryDiffEq.jl ode_event_tests.jl, terminate_callback2: bounce while t < 3.5, then terminate!.

    Expected (DiffEq, Vern7): u[end][1] < 1.3e-10, t[end] ~ 3 sqrt(50*2/9.81).  Here two transitions on the
    downcrossing, "bounce" (t < 3.5) and "stop" into a terminal mode (t >= 3.5): elastic impacts at T1
    (bounce) and 3 T1 = 9.58 (stop); termination "terminal" there, to crossing_tol; the ground is a
    relation, so |x| at the stop is bounded by its band, relation_tol (~4e-12, below DiffEq's 1.3e-10).
    """
    ground = "x <= 0 and v < 0"
    model = falling([hybrid.Transition("fly", "fly", ground + " and t < 3.5", {"v": "-v"}, label="bounce"),
                     hybrid.Transition("fly", "stopped", ground + " and t >= 3.5", label="stop")],
                    modes=[mode("fly", {"x": "v", "v": "-g"}), mode("stopped", {}, terminal=True)])
    traj = hybrid.simulate(model, 100.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "terminal"
    assert [jp.label for jp in traj.jumps] == ["bounce", "stop"]
    assert_allclose(times(traj.jumps), [T1, 3 * T1], rtol=0, atol=crossing_tol(G * T1, scale=H))
    assert abs(traj.final_state["x"]) <= relation_tol(G * T1, 0.0, 3 * T1)


@pytest.mark.parametrize("method", METHODS)
def test_bounce_then_exit_at_t4(method):
    """SciML/OrdinaryDiffEq.jl ode_event_tests.jl, bounce_then_exit: bounce, then ContinuousCallback(t - 4, terminate!).

    Expected (DiffEq): 0 < u[end][1] < 100, t[end] ~ 4.  Closed form: after the elastic impact at T1 the
    ball rises with v1 = g T1, so x(4) = v1 (4 - T1) - g (4 - T1)^2 / 2 = 21.37..., v(4) = v1 - g (4 - T1).
    Termination "event" at t = 4 (a time event: locate_tol), states to state_tol.
    """
    model = falling([bounce()], events=[hybrid.Event("t - 4", terminal=True, name="exit")])
    traj = hybrid.simulate(model, 100.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "event" and len(traj.jumps) == 1
    assert traj.t[-1] == pytest.approx(4.0, abs=locate_tol(4.0))
    v1, s = G * T1, 4.0 - T1
    assert 0 < traj.final_state["x"] < 100
    assert traj.final_state["x"] == pytest.approx(v1 * s - G * s * s / 2, abs=state_tol(H))
    assert traj.final_state["v"] == pytest.approx(v1 - G * s, abs=state_tol(v1))


@pytest.mark.parametrize("method", METHODS)
def test_ball_in_a_box_vector_callback(method):
    """SciML/OrdinaryDiffEq.jl test/Integrators_I/event_detection_tests.jl, fball with VectorContinuousCallback.

    u = (x, v, y, w): x'' = -9.8 from x = 50, and y' = w = 2 from y = 0 between walls at 0 and 10; both
    restitutions 0.9; on (0, 15).  Expected (DiffEq): 3 floor and 2 wall impacts.  (DiffEq's wall condition
    (10 - y) y is 0 at t0; the wall transitions here carry the velocity sign, so nothing is enabled at t0.)
    Closed forms: floor at T1, T1 (1 + 1.8), T1 (1 + 1.8 + 1.62) with T1 = sqrt(100/9.8); walls at 5
    (y = 10) and 5 + 10/1.8 = 10.556 (y = 0); labels in time order.  Times to crossing_tol (rates: the
    impact speeds, at least 1.8).
    """
    g, e = 9.8, 0.9
    t1 = math.sqrt(2 * 50 / g)
    model = automaton(["x", "v", "y", "w"], [mode("box", {"x": "v", "v": "-g", "y": "w"})],
                      [hybrid.Transition("box", "box", "x <= 0 and v < 0", {"v": "-e*v"}, label="floor"),
                       hybrid.Transition("box", "box", "y >= 10 and w > 0", {"w": "-e*w"}, label="right wall"),
                       hybrid.Transition("box", "box", "y <= 0 and w < 0", {"w": "-e*w"}, label="left wall")],
                      x0={"x": 50.0, "v": 0.0, "y": 0.0, "w": 2.0}, params={"g": g, "e": e})
    traj = hybrid.simulate(model, 15.0, **solver(method), rtol=RTOL, atol=ATOL)
    expected = sorted([(t1, "floor"), (t1 * 2.8, "floor"), (t1 * 4.42, "floor"),
                       (5.0, "right wall"), (5.0 + 10 / 1.8, "left wall")])
    assert [jp.label for jp in traj.jumps] == [label for _, label in expected]
    assert_allclose(times(traj.jumps), [t for t, _ in expected], rtol=0, atol=crossing_tol(1.8, scale=50.0))


# --- events on step ends, successive events, hidden crossings ----------------------------------------------

def clock(events, x0=0.0):
    """One state x' = 1 (steps of first_step = max_step land exactly on multiples of it), no transitions."""
    return automaton(["x"], [mode("m", {"x": "1"})], x0={"x": x0}, events=events)


@pytest.mark.parametrize("method", METHODS)
def test_event_on_a_fixed_step_end(method):
    """SciML/DifferentialEquations.jl#215; OrdinaryDiffEq.jl ode_event_tests.jl "hits values on the steps".

    DiffEq: condition t_event - t with only affect_neg! (the downcrossing), dt = 10, t_event = 100 a step
    end: the callback must be triggered.  Here x' = 1 on (0, 200), first_step = max_step = 10, event
    100 - t with direction -1: exactly one record at t = 100 (a step end, so 100.0 is a sample), although
    the function is 0 at the end of one step and the start of the next (scipy would record 100 twice).
    With direction +1 nothing is recorded.  One-state model.
    """
    model = clock([hybrid.Event("100 - t", direction=-1, name="down"),
                   hybrid.Event("100 - t", direction=+1, name="up")])
    traj = hybrid.simulate(model, 200.0, **solver(method), first_step=10.0, max_step=10.0)
    assert 100.0 in traj.t
    (rec,) = records(traj, "down")
    assert rec.t == pytest.approx(100.0, abs=locate_tol(100.0)) and rec.direction == -1
    assert records(traj, "up") == []


@pytest.mark.parametrize("method", METHODS)
def test_two_roots_on_consecutive_step_ends(method):
    """SciML/DiffEqBase.jl#271 ("Fix missed callback", issue #266): condition (t - 0.5)(t - 0.6), dt = 0.1.

    DiffEq printed one "ping" before the fix, two after.  Here x' = 1 on (0, 1) with first_step =
    max_step = 0.1: 0.5 and 0.6 are step ends, so the function is exactly 0 at both ends of the step
    [0.5, 0.6] (and negative inside).  Expected: two records, 0.5 (direction -1) and 0.6 (+1), to locate_tol.
    (scipy records 0.5 twice and 0.6 once here: measured t_events [0.5, 0.5, 0.6].)  One-state model.
    """
    traj = hybrid.simulate(clock([hybrid.Event("(t - 0.5)*(t - 0.6)", name="ping")]), 1.0, **solver(method),
                           first_step=0.1, max_step=0.1)
    assert 0.5 in traj.t and 0.6 in traj.t
    recs = records(traj, "ping")
    assert [r.direction for r in recs] == [-1, +1]
    assert_allclose(times(recs), [0.5, 0.6], rtol=0, atol=locate_tol(1.0))


POLY = "({u} - 0.1)*({u} - 0.4)*({u} - 0.8)"


@pytest.mark.parametrize("backward", [False, True], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_successive_roots_of_one_event(method, backward):
    """SciML/DiffEqBase.jl test/downstream/callback_detection.jl, "Successive same event detection" (tdir = 1, -1).

    f = 1, u0 = 0, dt = 0.25 on (0, tdir); poly(s) = (s - 0.1)(s - 0.4)(s - 0.8), events poly(tdir t),
    the pair (poly(tdir t), poly(tdir t - 0.1)), and the quadratic-root versions poly(t^2) and
    (poly(t^2), poly(t^2 - 0.1)).  Expected (DiffEq): tdir * (event times) = [0.1, 0.4, 0.8];
    [0.1, 0.2, 0.4, 0.5, 0.8, 0.9] for the pair ("linear roots (can step on exact root)": 0.5 is a step
    end and (0.5 - 0.1) - 0.4 == 0 exactly in floating point); sqrt of those for the quadratic roots.
    Here: first_step = max_step = 0.25, records in the order met, each root once, to locate_tol
    (functions of t only).  DiffEq writes the quadratic versions poly(t^2) for both directions (roots at
    t = tdir sqrt(r)); so does this test.  The DiffEq variant whose affect! nudges integrator.t has no
    counterpart (an event cannot change t).
    """
    sign = -1.0 if backward else 1.0
    s = "(-t)" if backward else "t"
    events = [hybrid.Event(POLY.format(u=s), name="poly"),
              hybrid.Event(POLY.format(u=f"({s} - 0.1)"), name="shifted")]
    t_span = (0.0, sign)
    traj = hybrid.simulate(clock(events), t_span, **solver(method), first_step=0.25, max_step=0.25)
    assert sign * 0.5 in traj.t
    assert_allclose(sign * times(records(traj, "poly")), [0.1, 0.4, 0.8], rtol=0, atol=locate_tol(1.0))
    assert_allclose(sign * times(traj.events), [0.1, 0.2, 0.4, 0.5, 0.8, 0.9], rtol=0, atol=locate_tol(1.0))
    assert [r.name for r in traj.events] == ["poly", "shifted"] * 3
    quad = [hybrid.Event(POLY.format(u="t**2"), name="poly"),
            hybrid.Event(POLY.format(u="(t**2 - 0.1)"), name="shifted")]
    traj = hybrid.simulate(clock(quad), t_span, **solver(method), first_step=0.25, max_step=0.25)
    assert_allclose(sign * times(traj.events), np.sqrt([0.1, 0.2, 0.4, 0.5, 0.8, 0.9]), rtol=0,
                    atol=locate_tol(1.0))


@pytest.mark.parametrize("backward", [False, True], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_successive_different_events_in_one_step(method, backward):
    """SciML/DiffEqBase.jl test/downstream/callback_detection.jl, "Successive different callbacks in same integration
    step" (SciML/DiffEqBase.jl#1231).

    f = 1, one step dt = 2 over (-1, 1): a callback on t and a vector callback on (t - 1e-8, t - 2e-8,
    t - 2e-7); expected record [0, 1, 2, 3] forward and [3, 2, 1, 0] over (1, -1).  Here first_step = 2
    (the whole span, one step of x' = 1) and four record-only events; expected: all four, in that
    order (reversed backward), each at its root to 1e-12 (brentq's absolute xtol is 4 eps ~ 9e-16 near 0;
    the roots are 1e-8 apart).
    """
    roots = [0.0, 1e-8, 2e-8, 2e-7]
    events = [hybrid.Event("t", name="e0")] + [hybrid.Event(f"t - {r!r}", name=f"e{k}")
                                                 for k, r in enumerate(roots) if k]
    t_span = (1.0, -1.0) if backward else (-1.0, 1.0)
    traj = hybrid.simulate(clock(events), t_span, **solver(method), first_step=2.0)
    order = ["e0", "e1", "e2", "e3"]
    assert [r.name for r in traj.events] == (order[::-1] if backward else order)
    for r in traj.events:
        assert r.t == pytest.approx(roots[int(r.name[1])], abs=1e-12)
        assert r.direction == (-1 if backward else +1)


@pytest.mark.parametrize("method", METHODS)
def test_hidden_pair_inside_one_step(method):
    """SciML/DiffEqBase.jl src/callbacks.jl, determine_event_occurance with interp_points (default 10).

    DiffEq looks for sign changes at interp_points equally spaced points of each step, so two roots
    closer than 1/9 of a step hide from the default.  Here one step of x' = 1 over (0, 1) (first_step =
    1) and the event (x - 0.3)(x - 0.35), negative only on (0.3, 0.35), both ends of the step positive.
    The in-step check is exact for a relation quadratic in t (docs/semantics.md), so both roots must be
    recorded: 0.3 (-1), 0.35 (+1), to crossing_tol with rate |g'| = 0.05.  One-state model.
    """
    traj = hybrid.simulate(clock([hybrid.Event("(x - 0.3)*(x - 0.35)", name="window")]), 1.0, **solver(method),
                           first_step=1.0, rtol=RTOL, atol=ATOL)
    recs = records(traj, "window")
    assert [r.direction for r in recs] == [-1, +1]
    assert_allclose(times(recs), [0.3, 0.35], rtol=0, atol=crossing_tol(0.05))


@pytest.mark.parametrize("method", METHODS)
def test_vector_callback_crossing_directions(method):
    """SciML/OrdinaryDiffEq.jl ode_event_tests.jl, "VectorContinuousCallback crossing-direction sign (#3594)".

    u1' = -sin t, u2' = -3 sin 3t, u(0) = (1, 1) on (0, pi): u1 = cos t, u2 = cos 3t.  Expected (DiffEq,
    within 1e-2 of the closed-form roots): u2 down at pi/6, up at pi/2, down at 5pi/6; u1 down at pi/2 --
    at pi/2 both cross at one instant.  Here the closed-form times to crossing_tol (rates |u'| = 1 and 3),
    the exact directions, the records in time order, and the state at each record on the far side of
    the crossing or on the zero (direction * u >= 0: DiffEq's RightRootFind; docs/semantics.md "far side").
    """
    model = automaton(["u1", "u2"], [mode("m", {"u1": "-sin(t)", "u2": "-3*sin(3*t)"})],
                      x0={"u1": 1.0, "u2": 1.0}, events=[hybrid.Event("u1"), hybrid.Event("u2")])
    traj = hybrid.simulate(model, (0.0, math.pi), **solver(method), rtol=RTOL, atol=ATOL)
    u1, u2 = records(traj, "u1"), records(traj, "u2")
    assert [r.direction for r in u1] == [-1]
    assert [r.direction for r in u2] == [-1, +1, -1]
    assert_allclose(times(u1), [math.pi / 2], rtol=0, atol=crossing_tol(1.0))
    assert_allclose(times(u2), [math.pi / 6, math.pi / 2, 5 * math.pi / 6], rtol=0, atol=crossing_tol(3.0))
    assert np.all(np.diff(times(traj.events)) >= 0)
    for r in traj.events:
        assert r.direction * r.state[r.name] >= 0


@pytest.mark.parametrize("method", METHODS)
def test_condition_pinned_at_zero_does_not_refire(method):
    """SciML/OrdinaryDiffEq.jl ode_event_tests.jl, "VectorContinuousCallback stuck-at-zero (#3627)".

    DiffEq: u' = (0.5, p), conditions u1 - 5 and u2 - 1; the affect of the second sets p = 0, so u2 - 1
    sits at 0 for the rest of the run; expected: exactly two firings, (t = 1, u2) and (t = 10, u1).
    Here the affect is a transition rise -> stuck at x2 >= 1 with reset x2 := 1 (so x2 - 1 is exactly 0
    in "stuck"); "stuck" carries the event x2 - 1, which never changes sign there and must never be
    recorded; the automaton-wide event x1 - 5 is recorded once, at 10 (+1).  Expected: one jump at t = 1
    (to guard_tol: x2 >= 1 holds within its relation band), one record at 10 to crossing_tol(0.5).
    """
    model = automaton(["x1", "x2"],
                      [mode("rise", {"x1": "0.5", "x2": "1"}),
                       mode("stuck", {"x1": "0.5"}, events=[hybrid.Event("x2 - 1", name="pinned")])],
                      [hybrid.Transition("rise", "stuck", "x2 >= 1", {"x2": "1"}, label="stick")],
                      x0={"x1": 0.0, "x2": 0.0}, events=[hybrid.Event("x1 - 5", name="five")])
    traj = hybrid.simulate(model, 20.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "t_final"
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(1.0, abs=guard_tol(1.0, scale=2.0))
    assert records(traj, "pinned") == []
    (rec,) = records(traj, "five")
    assert rec.t == pytest.approx(10.0, abs=crossing_tol(0.5, scale=5.0)) and rec.direction == +1
    assert rec.mode == "stuck" and rec.j == 1


@pytest.mark.parametrize("method", METHODS)
def test_terminate_on_upcrossing_only(method):
    """SciML/DiffEqBase.jl test/downstream/community_callback_tests.jl, OrdinaryDiffEq.jl#1528.

    u2' = u3, u3' = -(u2 - u1), u1 = 0, u(0) = (0, 0, 1): u3 = cos t.  VectorContinuousCallback on u3 with
    affect! = terminate! and affect_neg! = nothing: the downcrossing at pi/2 is ignored, the upcrossing
    at 3pi/2 terminates.  Expected (DiffEq, default tolerances): t[end] = 4.712347213360699; closed form
    3 pi/2 = 4.71238898..., checked here to crossing_tol (rate 1) at rtol 1e-10.
    """
    model = automaton(["p", "q"], [mode("m", {"p": "q", "q": "-p"})], x0={"p": 0.0, "q": 1.0},
                      events=[hybrid.Event("q", direction=+1, terminal=True)])
    traj = hybrid.simulate(model, 10.0, **solver(method), rtol=RTOL, atol=ATOL)
    assert traj.termination == "event"
    assert traj.t[-1] == pytest.approx(1.5 * math.pi, abs=crossing_tol(1.0))
    assert [r.direction for r in traj.events] == [+1]


@pytest.mark.parametrize("method", METHODS)
def test_event_repeat_with_ulp_sized_steps(method):
    """SciML/OrdinaryDiffEq.jl test/Integrators_I/event_repeat_tests.jl: u' = u, u(0) = 1 on (0, 100 eps), dt = 4.7 eps.

    Conditions u - exp(k eps), k = 50, 60, 70, 80, 90; expected (DiffEq): each fires exactly once.  The
    state moves by about 4.7 ulp per step, so the conditions are 0 exactly at step ends (scipy's steppers
    with these steps record every one of them twice: measured).  Here first_step = max_step = 4.7 eps;
    expected: five records, one per event, in order.  Times: x rounds to a multiple of eps at every
    step (adding 4.7 eps gives 5 eps), so the level 1 + k eps is reached up to 0.5 eps per step early:
    |t - k eps| <= 0.5 eps * (steps so far) + 2 eps, i.e. within 12 eps over the 22 steps.
    The run is 22 steps (solve_ivp takes milliseconds), so it gets time_limit = 1 s of computing (a
    SimulationError past it; ample for 22 steps) to keep the suite bounded.  One-state model.
    """
    ks = [50, 60, 70, 80, 90]
    model = automaton(["x"], [mode("m", {"x": "x"})], x0={"x": 1.0},
                      events=[hybrid.Event(f"x - exp({k}*{EPS!r})", name=f"k{k}") for k in ks])
    traj = hybrid.simulate(model, (0.0, 100 * EPS), **solver(method), first_step=4.7 * EPS, max_step=4.7 * EPS,
                           time_limit=1.0)
    assert traj.termination == "t_final"
    assert [r.name for r in traj.events] == [f"k{k}" for k in ks]
    for r, k in zip(traj.events, ks):
        assert abs(r.t - k * EPS) <= 12 * EPS and r.direction == +1


# --- DiffEqCallbacks.jl CrossingCallback scenarios --------------------------------------------------------

PIECEWISE = ("(t - 1) if t < 1 else ((0.0 if t <= 2 else 2 - t) if t < 4 else "
             "((6 - t) if t < 6 else (0.0 if t <= 7 else 7 - t)))")


def piecewise(t):
    """The same function in Python: lands on 0 at 1 and returns (a touch), jumps - to + at 4, pauses on 0 on [6, 7]."""
    if t < 1:
        return t - 1
    if t < 4:
        return 0.0 if t <= 2 else 2 - t
    if t < 6:
        return 6 - t
    return 0.0 if t <= 7 else 7 - t


@pytest.mark.parametrize("backward", [False, True], ids=["forward", "backward"])
@pytest.mark.parametrize("method", METHODS)
def test_crossing_through_an_exact_zero_and_backward(method, backward):
    """SciML/DiffEqCallbacks.jl test/crossing_tests.jl, "crossing through an exact zero" and "backward".

    x = t - 2 on (0, 4) and on (4, 0): one crossing at 2.0 in the direction of integration (+1 forward,
    -1 backward); cos t on (5, 0): crossings at 3pi/2 (-1) then pi/2 (+1), in that order (DiffEq's
    ticks ~ [3pi/2, pi/2] with (prev, next) = (1, -1), (-1, 1)).  Functions of t only: to locate_tol.
    With DiffEq's right = true (the default) the state at a tick has the new sign, or is on the zero:
    here direction * g(t_record) >= 0 (docs/semantics.md, "far side").  max_step 0.1 as DiffEq's dtmax.
    One-state model with x' = 0.
    """
    t_span = (4.0, 0.0) if backward else (0.0, 4.0)
    model = automaton(["x"], [mode("m", {"x": "0"})], x0={"x": 0.0}, events=[hybrid.Event("t - 2")])
    traj = hybrid.simulate(model, t_span, **solver(method), max_step=0.1)
    (rec,) = traj.events
    d = -1 if backward else +1
    assert rec.direction == d and rec.t == pytest.approx(2.0, abs=locate_tol(2.0))
    assert d * (rec.t - 2.0) >= 0
    if backward:
        model = automaton(["x"], [mode("m", {"x": "0"})], x0={"x": 0.0}, events=[hybrid.Event("cos(t)")])
        traj = hybrid.simulate(model, (5.0, 0.0), **solver(method), max_step=0.1)
        assert [r.direction for r in traj.events] == [-1, +1]
        assert_allclose(times(traj.events), [1.5 * math.pi, 0.5 * math.pi], rtol=0, atol=locate_tol(5.0))
        for r in traj.events:
            assert r.direction * math.cos(r.t) >= 0


@pytest.mark.parametrize("method", METHODS)
def test_state_crossing_starting_on_zero(method):
    """SciML/DiffEqCallbacks.jl test/crossing_tests.jl, "state crossing": u' = cos t, u(0) = 0 (u = sin t) on (0, 7).

    Expected (DiffEq): ticks (prev, next) = (0, 1), (1, -1), (-1, 1): the start on zero counts (tick time
    <= 1e-12), then pi and 2pi (atol 1e-4); with right = true the sign at each tick is the new one.
    Here: records at 0 exactly (+1, the t0 rule of solve_ivp: test_scipy_events.py::test_event_zero_at_t0),
    pi (-1), 2pi (+1) to crossing_tol(1) at rtol 1e-10, and direction * u >= 0 at each record (far side,
    or on the zero).  One-state model; max_step 0.1 as DiffEq's dtmax.
    """
    model = automaton(["u"], [mode("m", {"u": "cos(t)"})], x0={"u": 0.0}, events=[hybrid.Event("u")])
    traj = hybrid.simulate(model, 7.0, **solver(method), max_step=0.1, rtol=RTOL, atol=ATOL)
    assert [r.direction for r in traj.events] == [+1, -1, +1]
    assert traj.events[0].t == 0.0
    assert_allclose(times(traj.events)[1:], [math.pi, 2 * math.pi], rtol=0, atol=crossing_tol(1.0))
    for r in traj.events:
        assert r.direction * r.state["u"] >= 0


@pytest.mark.parametrize("method", METHODS)
def test_touch_pause_and_jump_of_a_piecewise_function(method):
    """SciML/DiffEqCallbacks.jl test/crossing_tests.jl, "right = true" on its piecewise function, on (0, 8).

    g = t - 1 (t < 1), 0 on [1, 2], 2 - t on (2, 4), 6 - t on [4, 6), 0 on [6, 7], 7 - t after: it lands on
    zero at 1 and returns to negative at 2 (a touch), jumps from -2 to +2 at 4, lands on zero at 6 and
    continues to negative at 7.  DiffEq's CrossingCallback ticks every change of the sign class
    {-, 0, +} (4 ticks: 1.0, nextfloat(2.0), 4.0, 6.0).  This simulator's events are changes of the last
    non-zero sign (docs/semantics.md, "Record-only events": a touch of zero is not an event, a crossing
    that pauses on zero is one): expected two records, +1 at 4 (to locate_tol: "also where g jumps"),
    and -1 somewhere on the pause [6, 7] (DiffEq puts the landing at 6; the sign changes after 7; the
    test accepts either end), with direction * g(t_record) >= 0.  One-state model with x' = 0;
    max_step 0.1 as DiffEq's dtmax.
    """
    model = automaton(["x"], [mode("m", {"x": "0"})], x0={"x": 0.0}, events=[hybrid.Event(PIECEWISE, name="pw")])
    traj = hybrid.simulate(model, 8.0, **solver(method), max_step=0.1)
    assert [r.direction for r in traj.events] == [+1, -1]
    jump, pause = traj.events
    assert jump.t == pytest.approx(4.0, abs=locate_tol(4.0))
    assert 6.0 <= pause.t <= 7.0 + locate_tol(7.0)
    for r in traj.events:
        assert r.direction * piecewise(r.t) >= 0
