"""Bounded inputs (hybrid.signals) and non-urgent transitions (hybrid.policy), checked
against closed forms.

Inputs are parametrised as ARCH-COMP's falsification track does (piecewise-constant
control points, e.g. the automatic transmission's throttle; Ernst et al., "ARCH-COMP 2021
Category Report: Falsification"); may transitions have SpaceEx's semantics (Frehse et
al., "SpaceEx: Scalable Verification of Hybrid Systems", CAV 2011: a transition may fire
whenever its guard holds, and must before the invariant is left).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import hybrid
from hybrid import Automaton, Mode, Signal, Transition
from verification import falsify, strategies


def tank(**inputs):
    """h' = u from h = 0; emptied (h = 0) whenever h reaches 1."""
    return Automaton("tank", ["h"], {}, [Mode("fill", {"h": "u"}, outputs={"twice": "2*u"})],
                     [Transition("fill", "fill", "h >= 1", reset={"h": "0"}, label="empty")],
                     {"mode": "fill", "state": {"h": 0.0}}, inputs=inputs or {"u": [0.0, 2.0]})


def test_a_held_input_drives_the_flow_piece_by_piece():
    # u = 0.5 on [0, 1), 2 after: h = 0.5 at t = 1, then h = 0.5 + 2 (t - 1): 1 at 1.25, ...
    traj = hybrid.simulate(tank(), 3.0, inputs={"u": Signal([0.0, 1.0], [0.5, 2.0])})
    assert [jp.t for jp in traj.jumps] == pytest.approx([1.25, 1.75, 2.25, 2.75], abs=1e-12)
    assert traj.termination == "t_final"
    # the flow stops at the piece's end: a sample at t = 1 exactly, h = 0.5
    k = int(np.flatnonzero(traj.t == 1.0)[0])
    assert traj.x[k, 0] == pytest.approx(0.5, abs=1e-12)
    # the input as recorded and an output that reads it, per sample
    assert traj.input("u")[traj.t < 1.0] == pytest.approx(0.5)
    assert traj.input("u")[traj.t > 1.0] == pytest.approx(2.0)
    assert traj.output("twice") == pytest.approx(2 * traj.input("u"))
    assert traj.to_dict()["inputs"]["u"] == pytest.approx(list(traj.input("u")))


def test_a_linear_input_is_integrated_and_located_exactly():
    # u = t on [0, 2] (first-order hold): h = t^2 / 2 reaches 1 at t = sqrt(2)
    traj = hybrid.simulate(tank(), 1.9, inputs={"u": Signal([0.0, 2.0], [0.0, 2.0], hold="linear")})
    assert [jp.t for jp in traj.jumps] == pytest.approx([math.sqrt(2.0)], abs=1e-9)


def test_a_guard_on_the_input_fires_where_the_signal_crosses():
    model = Automaton("watch", ["c"], {}, [Mode("low", {"c": "1"}), Mode("high", {"c": "1"})],
                      [Transition("low", "high", "u >= 0.7", label="rise")],
                      {"mode": "low", "state": {"c": 0.0}}, inputs={"u": [0.0, 1.0]})
    # a ramp: the crossing is inside a piece, found through the slope's exact rate
    ramp = hybrid.simulate(model, 2.0, inputs={"u": Signal([0.0, 1.0], [0.0, 1.0], hold="linear")})
    assert ramp.jumps[0].t == pytest.approx(0.7, abs=1e-12)
    # a step of a held input: the guard holds from the step on, and fires at it
    step = hybrid.simulate(model, 2.0, inputs={"u": Signal([0.0, 1.3], [0.2, 0.9])})
    assert step.jumps[0].t == 1.3
    # a constant never crosses; the default is the range's centre (0.5 < 0.7)
    assert not hybrid.simulate(model, 2.0, inputs={"u": 0.6}).jumps
    assert not hybrid.simulate(model, 2.0).jumps
    assert hybrid.simulate(model, 2.0, inputs={"u": 0.8}).jumps[0].t == 0.0


def test_a_backward_run_retraces_a_held_input():
    model = Automaton("flow", ["h"], {}, [Mode("fill", {"h": "u"})], [], {"mode": "fill", "state": {"h": 0.0}},
                      inputs={"u": [0.0, 1.0]})
    signal = Signal([0.0, 0.5, 1.0], [0.2, 0.6, 0.1], hold="linear")
    # RK45 integrates a piecewise-linear u exactly when its steps end where the pieces do
    forward = hybrid.simulate(model, 2.0, inputs={"u": signal}, method="RK45")
    # the integral of the polygon: 0.5 (0.2 + 0.6) / 2 + 0.5 (0.6 + 0.1) / 2 + 0.1 * 1
    assert forward.x[-1, 0] == pytest.approx(0.2 + 0.175 + 0.1, abs=1e-13)
    back = hybrid.simulate(model, (2.0, 0.0), x0={"h": forward.x[-1, 0]}, inputs={"u": signal}, method="RK45")
    assert back.x[-1, 0] == pytest.approx(0.0, abs=1e-13)
    assert 0.0 in back.t and 0.5 in back.t and 1.0 in back.t  # the pieces' ends, met backward


@pytest.mark.parametrize("backend", ["vm", "compiled"])
def test_at_a_break_the_input_is_the_one_the_run_goes_on_with(backend):
    """At a held input's step a run goes on with the next piece in its direction: forward the
    one beginning there, backward the one ending there (hybrid.signals.InputSchedule.load).
    ``traj.input`` reads the signal the same way, as the outputs do; it used to read every run
    forward, so at the step of a backward run it gave the piece the run had just left, and the
    output that reads the input disagreed with it (found reviewing issue 16's leftovers)."""
    signal = Signal([0.0, 1.0], [0.5, 2.0])
    forward = hybrid.simulate(tank(), 1.2, inputs={"u": signal}, backend=backend)
    back = hybrid.simulate(tank(), (1.2, 0.0), x0={"h": 0.9}, inputs={"u": signal}, backend=backend)
    for traj, at_the_step in ((forward, 2.0), (back, 0.5)):
        at = np.flatnonzero(traj.t == 1.0)
        assert len(at) == 1 and traj.input("u")[at[0]] == at_the_step
        assert np.array_equal(traj.output("twice"), 2 * traj.input("u"))
        assert traj.to_dict()["inputs"]["u"] == list(traj.input("u"))
    # past the step, backward: h falls at the rate u = 0.5 from t = 1 on, 0.9 - 2 * 0.2 there
    assert back.x[np.flatnonzero(back.t == 1.0)[0], 0] == pytest.approx(0.5, abs=1e-12)
    assert back.x[-1, 0] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="side must be 'right' or 'left'"):
        signal(1.0, side="up")


def test_a_saved_trajectory_keeps_its_inputs(tmp_path):
    """``save``/``load`` keep the signals (their samples and hold) and the side a backward run
    reads them from, so that ``traj.input`` and the exports of a loaded run are the run's
    (they were dropped, and ``traj.input`` raised KeyError after ``load``: found by a review)."""
    signal = Signal([0.0, 1.0], [0.5, 2.0])
    for span in (1.2, (1.2, 0.0)):
        traj = hybrid.simulate(tank(), span, x0={"h": 0.9}, inputs={"u": signal})
        traj.save(tmp_path / "t.npz", outputs=["twice"])
        back = hybrid.HybridTrajectory.load(tmp_path / "t.npz")
        assert back.inputs == {"u": signal}
        assert np.array_equal(back.input("u"), traj.input("u"))
        assert back.to_dict(outputs=["twice"]) == traj.to_dict(outputs=["twice"])


@pytest.mark.parametrize("change, message", [
    ({"inputs": []}, "'inputs' must be dict"),
    ({"inputs": {"u": 3}}, "input 'u' is malformed"),
    ({"inputs": {"u": {"times": [0.0]}}}, "input 'u' is malformed"),
    ({"inputs": {"u": {"times": "abc", "values": [1.0]}}}, "input 'u' is malformed"),
    ({"inputs": {"u": {"times": [1.0, 0.0], "values": [1.0, 2.0]}}}, "times must increase"),
    ({"discrete": 5}, "'discrete' must be list"),
    ({"discrete": "h"}, "'discrete' must be list"),
    ({"discrete": ["k"]}, "the discrete ones among the states"),
    ({"input_side": "up"}, "'input_side' must be 'right' or 'left'"),
    ({"jumps": [{"t": 1.0}]}, "'jumps'[0] is malformed"),
    ({"state_names": ["h", "k"]}, "its arrays do not fit its states"),
    (None, "not a file written by HybridTrajectory.save"),
])
def test_a_malformed_trajectory_file_is_named(tmp_path, change, message):
    """A trajectory file is data: every malformed field is a ModelError naming the file and the
    field, not a TypeError from deep inside (found by the review of save/load)."""
    import json

    traj = hybrid.simulate(tank(), 1.2, inputs={"u": Signal([0.0, 1.0], [0.5, 2.0])})
    path = tmp_path / "t.npz"
    traj.save(path)
    if change is None:
        path.write_text("not an archive")
    else:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = {**json.loads(str(arrays.pop("meta"))), **change}
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(hybrid.ModelError, match=re.escape(f"trajectory file '{path}'") + ".*" + re.escape(message)):
        hybrid.HybridTrajectory.load(path)


@pytest.mark.parametrize("given, message", [
    ({"u": 3.0}, "input 'u' takes the value 3, outside its range"),
    ({"u": Signal([0.0, 1.0], [0.0, -1.0])}, "outside its range"),
    ({"v": 1.0}, "unknown input"),
    ({"u": lambda t: t}, "bare function"),
    ({"u": "fast"}, "expected a number or a hybrid.Signal"),
    ({"u": [1.0, 2.0]}, "expected a number or a hybrid.Signal"),
])
def test_bad_signals_are_named(given, message):
    with pytest.raises(hybrid.ModelError, match=message):
        hybrid.simulate(tank(), 1.0, inputs=given)


def test_bad_input_declarations_and_signals_are_named():
    with pytest.raises(hybrid.ModelError, match="inputs 'u': empty range"):
        tank(u=[1.0, 0.0])
    with pytest.raises(hybrid.ModelError, match="inputs 'u': expected a range"):
        tank(u=1.0)
    with pytest.raises(hybrid.ModelError, match="declared twice"):
        Automaton("clash", ["u"], {}, [Mode("m", {"u": "1"})], [], {"mode": "m", "state": {"u": 0.0}},
                  inputs={"u": [0, 1]})
    with pytest.raises(hybrid.ModelError, match="declares no inputs"):
        hybrid.simulate(Automaton("none", ["x"], {}, [Mode("m", {"x": "1"})], [], {"mode": "m", "state": {"x": 0}}),
                        1.0, inputs={"u": 1.0})
    with pytest.raises(hybrid.ModelError, match="times must increase"):
        Signal([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(hybrid.ModelError, match="hold must be"):
        Signal([0.0], [1.0], hold="cubic")
    sampled = Signal.from_function(math.sin, [0.0, 1.0, 2.0])
    assert sampled(1.5) == pytest.approx((math.sin(1.0) + math.sin(2.0)) / 2)


def test_inputs_and_may_transitions_round_trip_through_model_files(tmp_path):
    model = Automaton("both", ["x"], {}, [Mode("a", {"x": "u"}, invariant="x <= 2"), Mode("b", {"x": "-u"})],
                      [Transition("a", "b", "x >= 1", urgent=False, label="go")],
                      {"mode": "a", "state": {"x": 0.0}}, inputs={"u": [0.5, 1.5]})
    for suffix in ("toml", "json"):
        hybrid.dump(model, tmp_path / f"m.{suffix}")
        again = hybrid.load(tmp_path / f"m.{suffix}")
        assert again == model and again.inputs == {"u": (0.5, 1.5)} and not again.transitions[0].urgent
    assert "urgent = false" in (tmp_path / "m.toml").read_text()
    with pytest.raises(hybrid.ModelError, match="urgent must be true or false"):
        Transition("a", "b", "x >= 1", urgent="no")
    assert hybrid.evaluate(tank(), "fill", {"h": 0.0})["twice"] == 2.0  # u at the centre, 1
    assert hybrid.evaluate(tank(), "fill", {"h": 0.0}, inputs={"u": 0.25})["twice"] == 0.5


def switch(invariant: str | None = "x <= 3"):
    """x' = 1 in 'up', which may switch to 'down' (x' = -1) once x >= 1."""
    return Automaton("switch", ["x"], {}, [Mode("up", {"x": "1"}, invariant=invariant), Mode("down", {"x": "-1"})],
                     [Transition("up", "down", "x >= 1", urgent=False, label="turn")],
                     {"mode": "up", "state": {"x": 0.0}})


def test_policies_choose_when_a_may_transition_fires():
    def first(policy, model=None):
        traj = hybrid.simulate(model or switch(), 5.0, policy=policy)
        return traj.jumps[0].t if traj.jumps else None

    assert first("urgent") == pytest.approx(1.0, abs=1e-12)   # as soon as the guard holds
    assert first("lazy") == pytest.approx(3.0, abs=1e-12)     # only when the invariant forces it
    assert first([2.25]) == pytest.approx(2.25, abs=1e-12)    # a chosen delay after the entry
    assert first([0.5]) == pytest.approx(1.0, abs=1e-12)      # ... but never before the guard holds
    assert first([math.inf]) == pytest.approx(3.0, abs=1e-12)
    assert first(lambda name, t, state: 1.75 if name == "turn" else 0.0) == pytest.approx(1.75, abs=1e-12)
    # without an invariant a lazy choice never fires
    assert first("lazy", switch(invariant=None)) is None
    # seeded random: reproducible, and between the guard and the forced instant
    drawn = [first(seed) for seed in range(12)]
    assert drawn == [first(seed) for seed in range(12)]
    assert all(1.0 - 1e-12 <= t <= 3.0 + 1e-12 for t in drawn) and len(set(drawn)) > 3
    # an urgent transition out of the same mode is not delayed
    mixed = Automaton("mixed", ["x"], {}, [Mode("up", {"x": "1"}), Mode("down", {"x": "-1"}), Mode("stop", {})],
                      [Transition("up", "down", "x >= 1", urgent=False), Transition("up", "stop", "x >= 2")],
                      {"mode": "up", "state": {"x": 0.0}})
    assert [(jp.target, round(jp.t, 12)) for jp in hybrid.simulate(mixed, 5.0, policy="lazy").jumps] == [("stop", 2.0)]


def test_delays_are_consumed_per_mode_entry():
    # x bounces between 0 and 2 (up/down may switch at the ends, forced by the invariants)
    model = Automaton("pingpong", ["x"], {},
                      [Mode("up", {"x": "1"}, invariant="x <= 2"), Mode("down", {"x": "-1"}, invariant="x >= 0")],
                      [Transition("up", "down", "x >= 1", urgent=False), Transition("down", "up", "x <= 1", urgent=False)],
                      {"mode": "up", "state": {"x": 0.0}})
    traj = hybrid.simulate(model, 6.0, policy=[1.5, 0.0, math.inf])
    # up: delay 1.5 -> at t = 1.5 (x = 1.5); down: delay 0 -> at x = 1, t = 2; up: lazy -> x = 2 at t = 3;
    # then the delays are used up: urgent from there (down at x <= 1 ... immediately true at x = 2? no: x = 1, t = 4)
    assert [round(jp.t, 12) for jp in traj.jumps[:4]] == [1.5, 2.0, 3.0, 4.0]


@pytest.mark.parametrize("policy, message", [
    ("eager", "policy must be"), ([-1.0], "must be >= 0"), (["soon"], "not a number"), (True, "policy must be"),
    (lambda name, t, state: -1.0, "delay -1.0"), (lambda name, t, state: 1 / 0, "policy function failed"),
])
def test_bad_policies_are_named(policy, message):
    with pytest.raises(hybrid.ModelError, match=message):
        hybrid.simulate(switch(), 5.0, policy=policy)


def test_a_backward_run_with_may_transitions_is_refused():
    with pytest.raises(hybrid.ModelError, match="backward run of an automaton with non-urgent"):
        hybrid.simulate(switch(), (5.0, 0.0))


def test_falsification_searches_input_signals_and_choices():
    # tank without emptying: h(2) > 1.5 needs u near its top for most of the run
    plain = Automaton("tank", ["h"], {}, [Mode("fill", {"h": "u"})], [], {"mode": "fill", "state": {"h": 0.0}},
                      inputs={"u": [-1.0, 1.0]})
    found = falsify(lambda s: hybrid.simulate(plain, 2.0, inputs=s).x[-1, 0] <= 1.5,
                    strategies.signals(plain, 2.0, pieces=4), max_examples=300)
    assert found.falsified
    signal = found.counterexample["u"]
    assert len(signal.times) == 4 and all(-1.0 <= v <= 1.0 for v in signal.values)
    assert hybrid.simulate(plain, 2.0, inputs=found.counterexample).x[-1, 0] > 1.5
    # the piecewise-constant signal's integral is what decides: sum of values times 0.5
    assert sum(signal.values) * 0.5 == pytest.approx(hybrid.simulate(plain, 2.0, inputs=found.counterexample).x[-1, 0])
    # a may transition: x stays <= 2.5 unless the choice waits past x = 2.5
    late = falsify(lambda d: hybrid.simulate(switch(), 5.0, policy=d).x[:, 0].max() <= 2.5,
                   strategies.delays(switch(), 5.0))
    assert late.falsified and late.counterexample[0] > 2.5  # waits past x = 2.5 (inf: lazy)
    assert not falsify(lambda d: hybrid.simulate(switch(), 5.0, policy=d).x[:, 0].max() <= 3.0 + 1e-9,
                       strategies.delays(switch(), 5.0), max_examples=100).falsified
    with pytest.raises(hybrid.ModelError, match="no non-urgent transition"):
        strategies.delays(tank(), 1.0)
    with pytest.raises(hybrid.ModelError, match="declares no inputs"):
        strategies.signals(switch(), 1.0)


def test_proofs_quantify_over_inputs_and_see_may_transitions_as_passable():
    from verification import check_certificate, prove_invariant, prove_lyapunov

    model = Automaton("disturbed", ["x"], {}, [Mode("m", {"x": "-x + u"})], [], {"mode": "m", "state": {"x": 1.0}},
                      inputs={"u": [-0.1, 0.1]})
    # V' = 2x(-x + u) < 0 for x >= 0.5 whatever u in [-0.1, 0.1] does ...
    proved = prove_lyapunov(model, "x**2", {"x": (0.5, 1.0)})
    assert [f.outcome for f in proved.findings] == ["proved"]
    check = check_certificate(model, proved.certificate)
    assert check.ok and "u in [-0.1, 0.1]" in str(check)
    # ... but not near x = u: the counterexample names the input's value
    falsified = prove_lyapunov(model, "x**2", {"x": (0.05, 1.0)})
    finding, = falsified.findings
    assert finding.outcome == "falsified" and finding.counterexample["u"] >= finding.counterexample["x"] - 1e-12
    # a region may narrow an input; V may not read one (its rate along the flow is unknown)
    assert prove_lyapunov(model, "x**2", {"x": (0.05, 1.0), "u": (-0.1, 0.0)}).findings[0].outcome == "proved"
    with pytest.raises(hybrid.ModelError, match="reads the input"):
        prove_lyapunov(model, "x**2 + u", {"x": (0.5, 1.0)})

    def gate(urgent: bool):
        return Automaton("gate", ["x"], {}, [Mode("up", {"x": "1"}, invariant="x <= 3"), Mode("down", {"x": "-1"})],
                         [Transition("up", "down", "x >= 2", urgent=urgent)], {"mode": "up", "state": {"x": 0.0}})
    # {x <= 2.5} is invariant in 'up' only if the transition out at x = 2 must be taken
    outcome = {urgent: prove_invariant(gate(urgent), "up", "x - 2.5", {"x": (0.0, 3.0)}, jumps=False).findings[0].outcome
               for urgent in (True, False)}
    assert outcome == {True: "proved", False: "falsified"}
    view = hybrid.symbolic(gate(False))
    assert [tr.urgent for tr in view.transitions()] == [False]
    assert "deadline" not in str(view.transitions()[0].guard.to_sx())


def test_the_command_line_takes_inputs_and_a_policy(tmp_path):
    import subprocess

    model = Automaton("tank", ["h"], {}, [Mode("fill", {"h": "u"}, invariant="h <= 1.5")],
                      [Transition("fill", "fill", "h >= 1", reset={"h": "0"}, urgent=False)],
                      {"mode": "fill", "state": {"h": 0.0}}, inputs={"u": [0.0, 2.0]})
    hybrid.dump(model, tmp_path / "tank.toml")

    def run(*flags):
        out = subprocess.run(["hybrid", "simulate", str(tmp_path / "tank.toml"), "--t-final", "3",
                              "--json", str(tmp_path / "t.json"), *flags], capture_output=True, text=True)
        if out.returncode:
            return out.stderr
        import json
        return [jp["t"] for jp in json.loads((tmp_path / "t.json").read_text())["jumps"]]

    # u = 0.5 then 2 from t = 1: urgent empties at h = 1 (t = 1.25, 1.75, ...), lazy at h = 1.5
    assert run("--input", "u=0:0.5,1:2") == pytest.approx([1.25, 1.75, 2.25, 2.75], abs=1e-9)
    assert run("--input", "u=0:0.5,1:2", "--policy", "lazy") == pytest.approx([1.5, 2.25], abs=1e-9)
    assert run("--input", "u=1") == pytest.approx([1.0, 2.0, 3.0], abs=1e-9)
    # linear hold from 0 to 2 over [0, 2]: h = t^2 / 2 = 1 at sqrt(2)
    assert run("--input", "u=0:0,2:2", "--hold", "linear")[0] == pytest.approx(math.sqrt(2.0), abs=1e-9)
    assert "--input 'u=fast'" in run("--input", "u=fast")
    assert "outside its range" in run("--input", "u=5")
    assert "--policy 'soon'" in run("--policy", "soon")
    assert "no --input gives samples" in run("--hold", "linear")
    assert "no --input gives samples" in run("--input", "u=1", "--hold", "zero")
    subprocess.run(["hybrid", "simulate", str(tmp_path / "tank.toml"), "--t-final", "2", "--input", "u=0:0.5,1:2",
                    "--csv", str(tmp_path / "t.csv")], check=True, capture_output=True)
    header, *rows = (tmp_path / "t.csv").read_text().splitlines()
    assert header.split(",")[-1] == "u" and {row.split(",")[-1] for row in rows} == {"0.5", "2.0"}


# ---------------------------------------------------------------- found by a hostile review


def test_a_crossing_at_a_piece_end_is_decided_on_the_new_piece():
    """x reaches 1 at t = 1 exactly where u steps from 2 to 0: the guard x >= 1 and u >= 1 is
    false at every instant (signals are right-continuous), so nothing fires; the run was
    deciding on the old piece and resetting with the new one (x = 3 - 2u = 3)."""
    model = Automaton("p", ["x"], {}, [Mode("a", {"x": "1"}, invariant="x <= 1.2"), Mode("b", {"x": "-1"})],
                      [Transition("a", "b", "x >= 1 and u >= 1", reset={"x": "3 - 2*u"}, label="go")],
                      {"mode": "a", "state": {"x": 0.0}}, inputs={"u": [0, 2]})
    for method in ("LSODA", "RK45", "Radau"):
        traj = hybrid.simulate(model, 3.0, inputs={"u": Signal([0, 1], [2, 0])}, method=method)
        assert not traj.jumps and traj.termination == "blocked" and traj.t[-1] == pytest.approx(1.2, abs=1e-9)
    # the reverse step: the guard becomes true at the step and fires there, with the new u
    traj = hybrid.simulate(model, 3.0, inputs={"u": Signal([0, 1], [0, 2])})
    assert [(round(jp.t, 12), jp.post["x"]) for jp in traj.jumps] == [(1.0, -1.0)]
    # a sampled controller deciding on each new sample, not the previous one
    ctrl = Automaton("ctrl", ["c"], {}, [Mode("wait", {"c": "1"}), Mode("hi", {"c": "1"}), Mode("lo", {"c": "1"})],
                     [Transition(m, "hi", "c >= 1 and u >= 1", reset={"c": "0"}) for m in ("wait", "hi", "lo")]
                     + [Transition(m, "lo", "c >= 1 and u < 1", reset={"c": "0"}) for m in ("wait", "hi", "lo")],
                     {"mode": "wait", "state": {"c": 0.0}}, inputs={"u": [0, 2]})
    traj = hybrid.simulate(ctrl, 4.5, inputs={"u": Signal([0, 1, 2, 3, 4], [2, 0, 2, 0, 2])})
    assert [jp.target for jp in traj.jumps] == ["lo", "hi", "lo", "hi"]


def test_an_event_whose_sign_a_held_input_flips_is_recorded():
    model = Automaton("e", ["x"], {}, [Mode("m", {"x": "1"})], [], {"mode": "m", "state": {"x": 0.0}},
                      inputs={"u": [-1, 1]}, events=[hybrid.Event("u", direction=1, name="u_up")])
    traj = hybrid.simulate(model, 2.0, inputs={"u": Signal([0, 1], [-1, 1])})
    assert [(ev.name, ev.t, ev.direction) for ev in traj.events] == [("u_up", 1.0, 1)]
    stop = Automaton("e", ["x"], {}, [Mode("m", {"x": "1"})], [], {"mode": "m", "state": {"x": 0.0}},
                     inputs={"u": [-1, 1]}, events=[hybrid.Event("u", terminal=True, name="u_up")])
    traj = hybrid.simulate(stop, 2.0, inputs={"u": Signal([0, 1], [-1, 1])})
    assert traj.termination == "event" and traj.t[-1] == 1.0


def test_each_member_of_a_may_family_has_its_own_delay():
    model = Automaton("fam", ["x"], {"c": [1.0, 2.0]}, [Mode("m", {"x": "1"}, invariant="x <= 3"), Mode("n", {})],
                      [Transition("m", "n", "x >= c[j]", urgent=False, foreach={"j": "c"}, label="pick")],
                      {"mode": "m", "state": {"x": 0.0}})
    # pick[0] never by choice, pick[1] as soon as it may: only a per-member delay can say so
    assert [jp.label for jp in hybrid.simulate(model, 5.0, policy=[math.inf, 0.0]).jumps] == ["pick[1]"]
    names = []
    hybrid.simulate(model, 5.0, policy=lambda name, t, state: names.append(name) or 0.0, ties="declaration")
    assert names == ["pick[0]", "pick[1]"]


def test_sampling_checks_cover_inputs_and_small_errors_are_named(tmp_path):
    import subprocess

    from verification import check_invariant, check_lyapunov, check_structure, lie_derivative

    model = Automaton("d", ["x"], {}, [Mode("m", {"x": "-x + u"}, invariant="x <= 2"), Mode("n", {"x": "1"})],
                      [Transition("m", "n", "u >= 0.05 and x >= 1")], {"mode": "m", "state": {"x": 1.0}},
                      inputs={"u": [-0.1, 0.1]})
    assert {f.outcome for f in check_structure(model).findings} <= {"proved", "not falsified", "skipped"}
    assert check_lyapunov(model, "x**2", {"x": (0.5, 1.0)}, modes=["m"]).findings[0].outcome == "not falsified"
    flow = check_lyapunov(model, "x**2", {"x": (0.02, 1.0)}, modes=["m"]).findings[0]
    assert flow.outcome == "falsified" and flow.counterexample["u"] >= flow.counterexample["x"] - 1e-9
    level = check_invariant(model, "m", "x - 0.05", {"x": (0.0, 1.0)}, kind="sublevel").findings[0]
    assert level.outcome == "falsified" and level.counterexample["u"] == pytest.approx(0.1)
    assert str(lie_derivative(model, "m", "x**2")) == "((2.*x)*(u-x))"
    hybrid.dump(model, tmp_path / "d.toml")
    verify = subprocess.run(["hybrid", "verify", str(tmp_path / "d.toml")], capture_output=True, text=True)
    assert verify.returncode in (0, 1) and "Traceback" not in verify.stderr, verify.stderr
    with pytest.raises(hybrid.ModelError, match="seed must be an integer >= 0"):
        hybrid.simulate(switch(), 1.0, policy=-3)
    assert hybrid.simulate(switch(), 5.0, policy=np.array([2.0])).jumps[0].t == pytest.approx(2.0)
    with pytest.raises(hybrid.ModelError, match="outside its range"):
        hybrid.evaluate(tank(), "fill", {"h": 0.0}, inputs={"u": 5.0})
    with pytest.raises(hybrid.ModelError, match="needs a number"):
        hybrid.evaluate(tank(), "fill", {"h": 0.0}, inputs={"u": Signal([0.0], [1.0])})
    hybrid.dump(tank(), tmp_path / "tank.toml")
    out = subprocess.run(["hybrid", "simulate", str(tmp_path / "tank.toml"), "--input", "u=1:0.5,0:2"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "times must increase strictly" in out.stderr


def test_a_state_just_past_the_invariant_and_leaving_stops_at_once():
    """x0 = 3 + 1 ulp with x' = 1 and the invariant x <= 3: the invariant holds (within its
    tolerance) but the flow leaves it at once; the run flowed one whole solver step outside
    (to x = 3.00026) before stopping.  A lazy may transition is forced there, not a step later."""
    past = math.nextafter(3.0, 4.0)
    plain = Automaton("b", ["x"], {}, [Mode("m", {"x": "1"}, invariant="x <= 3")], [], {"mode": "m", "state": {"x": past}})
    traj = hybrid.simulate(plain, 5.0)
    assert traj.termination == "blocked" and traj.t[-1] == 0.0 and traj.x[-1, 0] == past
    forced = hybrid.simulate(switch().with_initial(x=past), 5.0, policy="lazy")
    assert forced.jumps[0].t == 0.0 and forced.jumps[0].pre["x"] == past
    # moving inwards from just past the boundary is a flow like any other
    inward = Automaton("i", ["x"], {}, [Mode("m", {"x": "-1"}, invariant="x <= 3")], [], {"mode": "m", "state": {"x": past}})
    assert hybrid.simulate(inward, 1.0).termination == "t_final"
