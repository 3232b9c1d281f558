"""Random automata (affine flows, guards, resets, priorities) and random states:
``simulate`` returns or raises only the library's own errors, every post-jump
state is the taken reset of its pre-jump state, and time never goes back."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hybrid
from hybrid import Automaton, Mode, ModelError, SimulationError, Transition

STATES = ("x", "y")
coef = st.integers(-3, 3).map(float)


@st.composite
def affine(draw):
    c = [draw(coef) for _ in range(3)]
    return c, f"{c[0]}*x + {c[1]}*y + {c[2]}"


@st.composite
def automata(draw):
    n_modes = draw(st.integers(1, 3))
    modes, flows = [], {}
    for m in range(n_modes):
        flow = {s: draw(affine()) for s in STATES}
        flows[f"m{m}"] = flow
        modes.append(Mode(f"m{m}", {s: text for s, (_, text) in flow.items()}))
    transitions, resets = [], []
    for k in range(draw(st.integers(0, 4))):
        source, target = f"m{draw(st.integers(0, n_modes - 1))}", f"m{draw(st.integers(0, n_modes - 1))}"
        (a, b, c), _ = draw(affine())
        op = draw(st.sampled_from(["<=", ">=", "<", ">"]))
        guard = f"{a}*x + {b}*y {op} {c}"
        reset_coeffs = {s: draw(affine()) for s in draw(st.sets(st.sampled_from(STATES)))}
        resets.append({s: co for s, (co, _) in reset_coeffs.items()})
        transitions.append(Transition(source, target, guard, {s: text for s, (_, text) in reset_coeffs.items()},
                                      priority=draw(st.integers(0, 2)), label=f"t{k}"))
    x0 = {s: draw(st.floats(-2, 2, allow_nan=False)) for s in STATES}
    model = Automaton(name="random", states=list(STATES), params={}, modes=modes, transitions=transitions,
                      initial={"mode": "m0", "state": x0})
    return model, resets


@given(automata(), st.sampled_from(["LSODA", "RK45"]), st.sampled_from(["error", "declaration"]))
def test_random_automata_behave(case, method, ties):
    model, resets = case
    try:
        traj = hybrid.simulate(model, 2.0, method=method, ties=ties, max_jumps=200)
    except SimulationError as exc:
        traj = exc.trajectory
        assert traj is not None and str(exc)
    except ModelError:
        raise AssertionError("a valid automaton must not raise ModelError at simulation") from None
    assert traj.termination in hybrid.TERMINATIONS + ("error",)
    assert np.all(np.diff(traj.t) >= 0), "samples go back in time"
    assert np.all(np.diff(traj.j) >= 0) and np.all(np.diff(traj.j) <= 1)
    labels = {f"t{k}": k for k in range(len(resets))}
    for jump in traj.jumps:
        coeffs = resets[labels[jump.label]]
        for s in STATES:
            if s in coeffs:
                a, b, c = coeffs[s]
                expected = a * jump.pre["x"] + b * jump.pre["y"] + c
            else:
                expected = jump.pre[s]
            assert abs(jump.post[s] - expected) <= 1e-12 * (1 + abs(expected))
    # Each jump's pre and post states appear as consecutive samples at the jump time.
    for jump in traj.jumps:
        k = int(np.nonzero((traj.j == jump.j + 1))[0][0])
        assert traj.t[k] == jump.t and traj.t[k - 1] == jump.t and traj.j[k - 1] == jump.j


# Nonlinear flows, guards and resets with singularities (sqrt and log of negatives, division by
# zero, overflow): whatever happens, the run ends, with a trajectory or with the library's own
# SimulationError. A hand run of 2000 examples over all six methods found no exception and no hang.
ATOMS = st.sampled_from(["x", "y", "1.0", "2.0", "-1.5", "t"])


def expressions(depth: int):
    if depth == 0:
        return ATOMS
    sub = expressions(depth - 1)
    return st.one_of(
        ATOMS,
        st.tuples(st.sampled_from(["+", "-", "*", "/"]), sub, sub).map(lambda p: f"({p[1]} {p[0]} {p[2]})"),
        st.tuples(st.sampled_from(["sqrt", "log", "exp", "sin", "abs", "tanh"]), sub).map(lambda p: f"{p[0]}({p[1]})"),
        st.tuples(sub, st.sampled_from([2, 3])).map(lambda p: f"({p[0]})**{p[1]}"))


@st.composite
def nonlinear_automata(draw):
    n_modes = draw(st.integers(1, 3))
    conditions = st.tuples(expressions(1), st.sampled_from(["<=", ">=", "<", ">"]), expressions(1)).map(" ".join)
    modes = [Mode(f"m{m}", {s: draw(expressions(2)) for s in STATES},
                  invariant=draw(st.one_of(st.none(), conditions))) for m in range(n_modes)]
    transitions = []
    for k in range(draw(st.integers(0, 4))):
        guard = draw(conditions)
        if draw(st.booleans()):
            guard = f"{guard} {draw(st.sampled_from(['and', 'or']))} {draw(conditions)}"
        transitions.append(Transition(f"m{draw(st.integers(0, n_modes - 1))}", f"m{draw(st.integers(0, n_modes - 1))}",
                                      guard, {s: draw(expressions(1)) for s in draw(st.sets(st.sampled_from(STATES)))},
                                      priority=draw(st.integers(0, 2)), label=f"t{k}"))
    x0 = {s: draw(st.floats(-2, 2, allow_nan=False)) for s in STATES}
    return Automaton(name="nonlinear", states=list(STATES), params={}, modes=modes, transitions=transitions,
                     initial={"mode": "m0", "state": x0})


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy inside scipy, on purpose singular models
@given(nonlinear_automata(), st.sampled_from(["LSODA", "RK45", "BDF", "Radau", "DOP853", "RK23"]))
def test_nonlinear_random_automata_end_with_a_trajectory_or_a_simulation_error(model, method):
    import signal

    from hybrid.run import Run

    # A budget that fails only on a real hang: every 30 s the run must have taken a solver step
    # or a jump since the last look (a slow but legitimate example, y' = sin(x**3), takes 43 s).
    runs, seen = [], [-1]
    original = Run.run

    def tracked(self):
        runs.append(self)
        return original(self)

    def look(*_):
        work = runs[-1].counts["steps"] + len(runs[-1].rec.jumps) if runs else 0
        if work == seen[0]:
            raise AssertionError(f"simulate made no progress for 30 s ({method}): {model.to_dict()}")
        seen[0] = work
        signal.alarm(30)

    signal.signal(signal.SIGALRM, look)
    signal.alarm(30)
    Run.run = tracked
    try:
        traj = hybrid.simulate(model, 2.0, method=method, max_jumps=200, ties="declaration")
    except SimulationError as exc:
        traj = exc.trajectory
        assert traj is not None and str(exc)
    finally:
        signal.alarm(0)
        Run.run = original
    assert np.all(np.diff(traj.t) >= 0), "samples go back in time"
