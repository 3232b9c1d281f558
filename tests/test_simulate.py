import math

import numpy as np
import pytest

import hybrid
from hybrid import Automaton, Mode, ModelError, SimulationError, Transition
from models import bouncing_ball, load_builtin, sampled_data, thermostat


def impacts(traj):
    return np.array([jp.t for jp in traj.jumps if jp.label == "bounce"])


@pytest.mark.parametrize("method", ["LSODA", "RK45", "DOP853", "Radau"])
def test_ball_impact_times_match_closed_form(method):
    ball = bouncing_ball.build(e=0.8, height=bouncing_ball.hybrid_height(1.0))
    traj = hybrid.simulate(ball, 20.0, method=method, rtol=1e-10, atol=1e-12)
    times = impacts(traj)
    assert len(times) >= 35
    exact = np.array(bouncing_ball.impact_times(ball, len(times)))
    assert np.max(np.abs(times[:35] - exact[:35])) < 1e-7


def test_ball_zeno_time_is_reported():
    for e, height in [(0.8, 1.0), (0.5, 2.0), (0.9, 0.3)]:
        ball = bouncing_ball.build(e=e, height=height)
        traj = hybrid.simulate(ball, 100.0, rtol=1e-10, atol=1e-12)
        assert traj.termination == "zeno", traj.message
        # Measured (LSODA, horizon sqrt(1e-10) = 1e-5): 2.1e-9, 1.9e-10, 1.5e-8.  The last impact is
        # about 1e-5 before the accumulation point, so a Zeno time without extrapolation fails this.
        assert traj.zeno_time == pytest.approx(bouncing_ball.zeno_time(ball), abs=1e-7)
        assert traj.status == 1 and not traj.success


def test_ball_energy_drops_by_e_squared_each_bounce():
    ball = bouncing_ball.build(e=0.7, height=2.0)
    g, e = ball.params["g"], ball.params["e"]
    traj = hybrid.simulate(ball, 10.0, rtol=1e-10, atol=1e-12)

    def energy(state):
        return g * state["x"] + 0.5 * state["v"] ** 2

    pre = np.array([energy(jp.pre) for jp in traj.jumps[:20]])
    post = np.array([energy(jp.post) for jp in traj.jumps[:20]])
    assert np.allclose(post, e ** 2 * pre, rtol=1e-9, atol=1e-12)
    # The flow conserves energy, so the energy before bounce k+1 is e^2 times that before bounce k.
    assert np.allclose(pre[1:], e ** 2 * pre[:-1], rtol=1e-7)


def test_thermostat_switching_times_match_closed_form():
    model = thermostat.build()
    traj = hybrid.simulate(model, 1000.0, rtol=1e-10, atol=1e-12)
    assert traj.termination == "t_final"
    assert len(traj.jumps) == 247
    exact = np.array(thermostat.switch_times(model, 247))
    assert np.max(np.abs(impacts_all(traj) - exact)) < 1e-6
    labels = [jp.label for jp in traj.jumps]
    assert labels[:3] == ["switch off", "switch on", "switch off"]
    assert all(abs(jp.pre["x"] - (22.0 if jp.label == "switch off" else 18.0)) < 1e-8 for jp in traj.jumps)


def impacts_all(traj):
    return np.array([jp.t for jp in traj.jumps])


def test_sampled_data_matches_exact_discretisation():
    model = sampled_data.build()
    traj = hybrid.simulate(model, 2.0, rtol=1e-11, atol=1e-13)
    xs = np.array([jp.pre["x"] for jp in traj.jumps])
    assert len(xs) == 21
    assert np.allclose(xs, sampled_data.samples(model, len(xs)), rtol=1e-8, atol=1e-12)
    assert np.allclose([jp.t for jp in traj.jumps], np.arange(21) * 0.1, atol=1e-9)
    assert np.allclose(traj.output("error"), np.abs(traj.state("x")))


def test_python_toml_json_give_identical_trajectories(tmp_path):
    python_ball = bouncing_ball.build()
    file_ball = load_builtin("bouncing_ball")
    hybrid.dump(python_ball, tmp_path / "b.json")
    hybrid.dump(file_ball, tmp_path / "b.toml")
    runs = [hybrid.simulate(m, 3.0, rtol=1e-10) for m in
            (python_ball, file_ball, hybrid.load(tmp_path / "b.json"), hybrid.load(tmp_path / "b.toml"))]
    for other in runs[1:]:
        assert np.array_equal(other.t, runs[0].t)
        assert np.array_equal(other.x, runs[0].x)
        assert [jp.t for jp in other.jumps] == [jp.t for jp in runs[0].jumps]


def exp_decay(k=1.0):
    return Automaton(name="decay", states=["x"], params={"k": k}, modes=[Mode("on", {"x": "-k*x"})],
                     transitions=[], initial={"mode": "on", "state": {"x": 1.0}})


def test_flow_matches_exponential_and_dense_output():
    traj = hybrid.simulate(exp_decay(0.5), 4.0, rtol=1e-11, atol=1e-13, dense_output=True)
    assert traj.termination == "t_final" and traj.t[-1] == 4.0
    assert np.allclose(traj.state("x"), np.exp(-0.5 * traj.t), rtol=1e-9)
    for t in (0.3, 1.7, 3.99):
        assert traj.at(t)["x"] == pytest.approx(math.exp(-0.5 * t), rel=1e-8)
    with pytest.raises(ValueError):
        traj.at(5.0)


def test_params_override_without_rebuilding():
    model = exp_decay(1.0)
    traj = hybrid.simulate(model, 1.0, params={"k": 2.0}, rtol=1e-11, atol=1e-13)
    assert traj.final_state["x"] == pytest.approx(math.exp(-2.0), rel=1e-8)
    with pytest.raises(ModelError, match="unknown parameter"):
        hybrid.simulate(model, 1.0, params={"q": 2.0})


def test_t_eval_gives_those_samples_plus_jump_samples():
    traj = hybrid.simulate(exp_decay(), 2.0, t_eval=np.linspace(0, 2, 11), rtol=1e-10)
    assert np.allclose(traj.t, np.linspace(0, 2, 11))
    ball = hybrid.simulate(bouncing_ball.build(), 1.0, t_eval=[0.25, 0.5, 0.75])
    t1 = bouncing_ball.first_impact(bouncing_ball.build())
    assert list(ball.t[:2]) == [0.0, 0.25] and np.count_nonzero(np.isclose(ball.t, t1)) == 2


def test_time_guard_fires_exactly():
    model = Automaton(name="timer", states=["x"], params={"T": 1.5},
                      modes=[Mode("a", {"x": "1"}), Mode("b", {"x": "-1"})],
                      transitions=[Transition("a", "b", "t >= T", label="timeout")],
                      initial={"mode": "a", "state": {"x": 0.0}})
    traj = hybrid.simulate(model, 3.0, rtol=1e-10)
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(1.5, abs=1e-12)
    assert traj.final_state["x"] == pytest.approx(0.0, abs=1e-9)
    assert traj.final_mode == "b"


def window_model():
    return Automaton(name="window", states=["x"], params={},
                     modes=[Mode("a", {"x": "1"}), Mode("b", {}, terminal=True)],
                     transitions=[Transition("a", "b", "(x - 30)*(x - 33) <= 0", label="enter")],
                     initial={"mode": "a", "state": {"x": 0.0}})


def test_crossing_inside_one_step_is_found():
    from scipy.integrate import solve_ivp

    # The guard holds only for x in [30, 33]; LSODA steps straight over it, so a check
    # of signs at step ends (what solve_ivp does) misses it.
    missed = solve_ivp(lambda t, y: [1.0], (0, 100), [0.0], method="LSODA", rtol=1e-8, atol=1e-10,
                       events=lambda t, y: (y[0] - 30) * (y[0] - 33))
    assert missed.t_events[0].size == 0
    steps = np.diff(missed.t)
    assert steps.max() > 3.0
    traj = hybrid.simulate(window_model(), 100.0, method="LSODA")
    assert traj.termination == "terminal"
    assert traj.jumps[0].t == pytest.approx(30.0, abs=1e-9)


def test_bounded_step_finds_what_sampling_alone_misses():
    # RK45 takes a step of ~89 here: even sampled at 4 interior points, the window
    # can fall between samples; max_step bounds that (documented in docs/semantics.md).
    traj = hybrid.simulate(window_model(), 100.0, method="RK45", max_step=1.0)
    assert traj.termination == "terminal" and traj.jumps[0].t == pytest.approx(30.0, abs=1e-9)


def one_mode(flow, initial, *transitions, invariant=None):
    """An automaton of one mode 'm' with the given flow and self-loops (guard, reset[, label])."""
    return Automaton(name="one", states=list(initial), params={}, modes=[Mode("m", flow, invariant=invariant)],
                     transitions=[Transition("m", "m", *tr) for tr in transitions],
                     initial={"mode": "m", "state": dict(initial)})


def test_terminal_blocked_and_max_jumps():
    ball = bouncing_ball.build()
    assert hybrid.simulate(ball, 100.0, max_jumps=5).termination == "max_jumps"
    stuck = one_mode({"x": "1"}, {"x": 0.0}, invariant="x <= 1")
    traj = hybrid.simulate(stuck, 5.0)
    assert traj.termination == "blocked" and traj.t[-1] == pytest.approx(1.0, abs=1e-9)
    start_outside = hybrid.simulate(stuck, 5.0, x0={"x": 2.0})
    assert start_outside.termination == "blocked" and start_outside.t[-1] == 0.0


def test_jump_chain_at_one_instant_counts_j():
    model = Automaton(name="chain", states=["x"], params={},
                      modes=[Mode("a", {"x": "1"}), Mode("b", {"x": "1"}), Mode("c", {"x": "1"}),
                             Mode("d", {}, terminal=True)],
                      transitions=[Transition("a", "b", "x >= 1", {"x": "x + 1"}),
                                   Transition("b", "c", "x >= 2", {"x": "x + 1"}),
                                   Transition("c", "d", "x >= 3")],
                      initial={"mode": "a", "state": {"x": 0.0}})
    traj = hybrid.simulate(model, 10.0)
    assert traj.termination == "terminal"
    assert [jp.j for jp in traj.jumps] == [0, 1, 2]
    assert all(jp.t == traj.jumps[0].t for jp in traj.jumps)
    assert list(traj.j[-4:]) == [0, 1, 2, 3] and list(traj.mode[-4:]) == ["a", "b", "c", "d"]


def test_last_transition_does_not_refire_on_its_boundary():
    # Guard x <= 0 alone: right after the reset the state still satisfies it.
    model = Automaton(name="ball2", states=["x", "v"], params={"e": 0.5},
                      modes=[Mode("fly", {"x": "v", "v": "-9.81"}, invariant="x >= 0")],
                      transitions=[Transition("fly", "fly", "x <= 0", {"v": "-e*v"}, label="bounce")],
                      initial={"mode": "fly", "state": {"x": 1.0, "v": 0.0}})
    traj = hybrid.simulate(model, 1.0, rtol=1e-10)
    assert len(traj.jumps) == 2
    gaps = np.diff([jp.t for jp in traj.jumps])
    assert gaps[0] == pytest.approx(2 * 0.5 * math.sqrt(2 / 9.81), rel=1e-8)


def test_priorities_and_ties():
    def model(p1, p2):
        return Automaton(name="tie", states=["x"], params={},
                         modes=[Mode("a", {"x": "1"}), Mode("b", {}), Mode("c", {})],
                         transitions=[Transition("a", "b", "x >= 1", priority=p1, label="to b"),
                                      Transition("a", "c", "x >= 1", priority=p2, label="to c")],
                         initial={"mode": "a", "state": {"x": 0.0}})
    assert hybrid.simulate(model(1, 2), 2.0).jumps[0].target == "c"
    assert hybrid.simulate(model(3, 2), 2.0).jumps[0].target == "b"
    with pytest.raises(SimulationError, match=r"'to b' \(guard x >= 1\) and 'to c' \(guard x >= 1\) are enabled together") as info:
        hybrid.simulate(model(0, 0), 2.0)
    assert info.value.t == pytest.approx(1.0) and info.value.mode == "a"
    assert info.value.trajectory.t[-1] == pytest.approx(1.0)
    assert hybrid.simulate(model(0, 0), 2.0, ties="declaration").jumps[0].target == "b"


def test_nan_in_flow_guard_and_reset_raise_with_context():
    sqrt_flow = one_mode({"x": "-sqrt(x) - 1"}, {"x": 1.0})
    with pytest.raises(SimulationError, match="flow of mode 'm' is not finite") as info:
        hybrid.simulate(sqrt_flow, 5.0)
    err = info.value
    assert err.mode == "m" and err.t is not None and set(err.state) == {"x"}
    assert len(err.trajectory.t) >= 1 and err.trajectory.t[-1] <= 1.0
    # log of a negative number: NaN whichever side of x = 0 the crossing is located on.
    bad_reset = one_mode({"x": "-1"}, {"x": 1.0}, ("x <= 0", {"x": "log(x - 1)"}, 0, "divide"))
    with pytest.raises(SimulationError, match="reset of transition 'divide' is not finite") as info:
        hybrid.simulate(bad_reset, 5.0)
    assert info.value.t == pytest.approx(1.0, abs=1e-9)
    bad_guard = one_mode({"x": "-1"}, {"x": 1.0}, ("log(x) <= -50",))
    with pytest.raises(SimulationError, match=r"the guard of transition 'm -> m' is not finite \(relation "
                                              r"'log\(x\) <= -50', in mode 'm'\)"):
        hybrid.simulate(bad_guard, 5.0)


@pytest.mark.parametrize("method", ["LSODA", "RK45", "DOP853", "RK23", "BDF", "Radau"])
def test_finite_time_blow_up_ends_with_an_error_not_a_hang(method):
    # x' = x**2 from x = 1 escapes at t = 1; the guard (on y only) stays finite all along, and
    # scipy's LSODA stepper, left to itself, keeps reporting steps that do not advance.
    blow_up = one_mode({"x": "x*x", "y": "1"}, {"x": 1.0, "y": 0.0}, ("y >= 5", {"y": "0"}))
    with pytest.raises(SimulationError, match="solver failed|makes no progress|solver crawls") as info:
        hybrid.simulate(blow_up, 3.0, method=method)
    assert info.value.t == pytest.approx(1.0, abs=1e-5) and info.value.state["x"] > 1e6
    assert len(info.value.trajectory.t) < 100_000


@pytest.mark.parametrize("method", ["LSODA", "RK45", "BDF", "Radau"])
def test_flow_undefined_past_a_point_ends_with_a_simulation_error(method):
    # sqrt(x) is NaN once x < 0 (at t = 1); the guard does not depend on x or y.
    undefined = one_mode({"x": "-1", "y": "sqrt(x)"}, {"x": 1.0, "y": 0.0}, ("t >= 5", {"y": "0"}))
    with pytest.raises(SimulationError, match="not finite|solver failed") as info:
        hybrid.simulate(undefined, 3.0, method=method)
    # Measured: 1 + 6e-5 (LSODA, a step end past the point), 1 - 1.5e-4 (BDF: the start of the step
    # that raised), 1 to rounding (RK45, Radau).
    assert info.value.mode == "m" and info.value.t == pytest.approx(1.0, abs=1e-3)


def waypoint_model():
    return Automaton(
        name="waypoints", states=["x", "y"], discrete=["i"],
        params={"wx": [1.0, 1.0, 0.0], "wy": [0.0, 1.0, 1.0], "speed": 1.0},
        modes=[Mode("go", {"x": "speed*(wx[i] - x)/hypot(wx[i] - x, wy[i] - y)",
                           "y": "speed*(wy[i] - y)/hypot(wx[i] - x, wy[i] - y)"},
                    outputs={"distance": "hypot(wx[i] - x, wy[i] - y)"}),
               Mode("done", {}, terminal=True)],
        transitions=[Transition("go", "go", "distance <= 0.01 and i < 2", {"i": "i + 1"}, label="next"),
                     Transition("go", "done", "distance <= 0.01 and i >= 2", label="arrive")],
        initial={"mode": "go", "state": {"x": 0.0, "y": 0.0, "i": 0}})


def test_discrete_state_indexes_parameter_arrays():
    traj = hybrid.simulate(waypoint_model(), 10.0, rtol=1e-10)
    assert traj.termination == "terminal"
    assert [jp.post["i"] for jp in traj.jumps[:2]] == [1.0, 2.0]
    # Unit speed on straight legs, each ending 0.01 short of its waypoint.
    position, t, expected = np.zeros(2), 0.0, []
    for w in ([1.0, 0.0], [1.0, 1.0], [0.0, 1.0]):
        d = np.hypot(*(np.array(w) - position))
        t += d - 0.01
        expected.append(t)
        position = np.array(w) - 0.01 * (np.array(w) - position) / d
    assert np.allclose([jp.t for jp in traj.jumps], expected, atol=1e-8)
    assert set(np.unique(traj.state("i"))) == {0.0, 1.0, 2.0}
    assert np.all(traj.output("distance")[traj.mode == "go"] >= 0.01 - 1e-9)


def test_out_of_range_index_is_a_simulation_error():
    model = waypoint_model()
    with pytest.raises(SimulationError, match="not finite"):
        hybrid.simulate(model, 1.0, x0={"i": 7})


def test_transition_family_written_once():
    thresholds = [0.5, 1.25, 2.0, 3.5]
    model = Automaton(name="family", states=["x"], discrete=["k"], params={"c": thresholds},
                      modes=[Mode("m", {"x": "1"})],
                      transitions=[Transition("m", "m", "x >= c[j] and k == j", {"k": "j + 1"},
                                              label="pass", foreach={"j": "c"})],
                      initial={"mode": "m", "state": {"x": 0.0, "k": 0}})
    traj = hybrid.simulate(model, 5.0, rtol=1e-10)
    assert [jp.label for jp in traj.jumps] == [f"pass[{j}]" for j in range(4)]
    assert np.allclose([jp.t for jp in traj.jumps], thresholds, atol=1e-9)
    assert traj.final_state["k"] == 4


def test_discrete_reset_must_be_integer():
    model = Automaton(name="frac", states=["x"], discrete=["k"], params={},
                      modes=[Mode("m", {"x": "1"})],
                      transitions=[Transition("m", "m", "x >= 1", {"k": "0.5", "x": "0"}, label="half")],
                      initial={"mode": "m", "state": {"x": 0.0, "k": 0}})
    with pytest.raises(SimulationError, match="non-integer"):
        hybrid.simulate(model, 2.0)


def test_purely_discrete_clock_free_automaton():
    model = Automaton(name="timer", states=[], discrete=["n"], params={},
                      modes=[Mode("m", {})],
                      transitions=[Transition("m", "m", "t >= n + 1", {"n": "n + 1"}, label="tick")],
                      initial={"mode": "m", "state": {"n": 0}})
    traj = hybrid.simulate(model, 3.5)
    assert np.allclose([jp.t for jp in traj.jumps], [1.0, 2.0, 3.0], atol=1e-9)


def test_chattering_is_reported_as_zeno():
    # A relay whose flow pushes back into the switching surface from both sides.
    model = Automaton(name="relay", states=["x"], params={},
                      modes=[Mode("up", {"x": "-1"}), Mode("down", {"x": "1"})],
                      transitions=[Transition("up", "down", "x <= 0"), Transition("down", "up", "x >= 0")],
                      initial={"mode": "up", "state": {"x": 1.0}})
    traj = hybrid.simulate(model, 5.0)
    assert traj.termination == "zeno"
    assert traj.zeno_time == pytest.approx(1.0, abs=1e-6)


def test_bad_options_are_model_errors():
    with pytest.raises(ModelError, match="unknown method"):
        hybrid.simulate(exp_decay(), 1.0, method="Euler")
    with pytest.raises(ModelError, match="t_span"):
        hybrid.simulate(exp_decay(), (0.0, math.inf))
    with pytest.raises(ModelError, match="t_span"):
        hybrid.simulate(exp_decay(), (0.0, 1.0, 2.0))
    for bad in ({"rtol": -1.0}, {"atol": math.nan}, {"event_tol": -1e-9}, {"max_step": 0.0},
                {"first_step": 0.0}, {"first_step": math.inf}):
        with pytest.raises(ModelError, match=next(iter(bad))):
            hybrid.simulate(exp_decay(), 1.0, **bad)
    with pytest.raises(ModelError, match="unknown state"):
        hybrid.simulate(exp_decay(), 1.0, x0={"y": 1.0})
    with pytest.raises(ModelError, match="ties"):
        hybrid.simulate(exp_decay(), 1.0, ties="random")
    with pytest.raises(ModelError, match="expected a hybrid.Automaton"):
        hybrid.simulate("ball.toml", 1.0)


def test_save_load_npz(tmp_path):
    traj = hybrid.simulate(sampled_data.build(), 1.0)
    traj.save(tmp_path / "t.npz", outputs=["error"])
    back = hybrid.HybridTrajectory.load(tmp_path / "t.npz")
    assert np.array_equal(back.t, traj.t) and np.array_equal(back.x, traj.x)
    assert list(back.mode) == list(traj.mode) and np.array_equal(back.j, traj.j)
    assert back.jumps == traj.jumps and back.termination == traj.termination
    assert back.stats == traj.stats and traj.stats["steps"] > 0
    assert np.array_equal(back.output("error"), traj.output("error"))
    assert back.at(traj.t[5])["x"] == traj.x[5, 0]
    with pytest.raises(ValueError, match="dense_output=True"):
        back.at(0.5 * (traj.t[5] + traj.t[6]))



def test_a_loaded_trajectory_keeps_its_discrete_states_integers(tmp_path):
    """The discrete states' names are saved, so a loaded run's CSV writes them as integers as
    the run's own does (they were lost on load, and written as floats: found by a review)."""
    counter = Automaton("counter", ["x"], {}, [Mode("m", {"x": "1"})],
                        [Transition("m", "m", "x >= 1", reset={"x": "0", "k": "k + 1"})],
                        {"mode": "m", "state": {"x": 0.0, "k": 0}}, discrete=["k"])
    traj = hybrid.simulate(counter, 3.5)
    traj.save(tmp_path / "t.npz")
    back = hybrid.HybridTrajectory.load(tmp_path / "t.npz")
    assert back.discrete_names == traj.discrete_names == ("k",)
    traj.to_csv(tmp_path / "a.csv")
    back.to_csv(tmp_path / "b.csv")
    text = (tmp_path / "b.csv").read_text()
    assert text == (tmp_path / "a.csv").read_text() and ",3\n" in text


def test_plot_and_repr(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    for dense in (False, True):
        traj = hybrid.simulate(bouncing_ball.build(), 2.0, dense_output=dense)
        ax = traj.plot()
        # One line per state and flow interval (3 bounces: 4 intervals); the jumps drawn once, as
        # one collection of pre -> post steps for the state that jumps (v; x is continuous).
        assert len(traj.jumps) == 3 and len(ax.lines) == 2 * 4
        (steps,) = ax.collections
        assert len(steps.get_segments()) == 3
        assert sum(len(line.get_xdata()) for line in ax.lines) >= 2 * len(traj.t)
        ax.figure.savefig(tmp_path / "p.png")
        assert (tmp_path / "p.png").stat().st_size > 1000
    assert "bouncing_ball" in repr(traj) and "| t |" in traj._repr_markdown_()


def test_at_chooses_the_jump_count():
    traj = hybrid.simulate(bouncing_ball.build(), 1.0, rtol=1e-10, dense_output=True)
    t1 = traj.jumps[0].t
    assert traj.at(t1, j=0)["v"] < 0 < traj.at(t1, j=1)["v"]
    assert traj.at(t1)["v"] > 0
    g = 9.81
    assert traj.at(0.3, j=0)["x"] == pytest.approx(1.0 - 0.5 * g * 0.09, rel=1e-9)


def test_progress_bar_reaches_the_end(capsys):
    traj = hybrid.simulate(thermostat.build(), 50.0, progress=True)
    assert traj.termination == "t_final"
    assert "thermostat" in capsys.readouterr().err


def test_an_output_alone_gives_the_floats_of_its_modes_outputs_together():
    """traj.output evaluates the one output asked for (hybrid.compile.Compiled.output), not all
    of the mode's: the same floats as the mode's outputs function, on a family of outputs that
    share subexpressions, at the run's samples (its parameters loaded)."""
    from hybrid.analysis import parameter_vector
    from hybrid.compile import Evaluator, compiled

    model = Automaton(
        name="outputs_alone", states=["x"], params={"px": [2.0, 5.0, 9.0], "k": 0.7},
        modes=[Mode("m", {"x": "cos(k*t) + 0.3"}, outputs={
            "dist": {"foreach": {"i": "px"}, "value": "abs(sin(x) * k - px[i]) / (1 + x**2)"},
            "gap": "min(dist, 100)", "near": "argmin(dist)", "mix": "exp(-k*x) * sin(x) * k + x**3"}),
            Mode("n", {"x": "-1"}, outputs={"gap": "x"})],
        transitions=[Transition("m", "n", "x >= 2.5")], initial={"mode": "m", "state": {"x": 0.1}})
    traj = hybrid.simulate(model, 20.0, rtol=1e-10)
    in_m = traj.mode == "m"
    assert 20 < in_m.sum() < len(traj.t)  # both modes visited
    # an output a mode lacks is NaN there; one it has is its own
    assert np.isnan(traj.output("mix")[~in_m]).all() and np.array_equal(traj.output("gap")[~in_m], traj.state("x")[~in_m])
    comp = compiled(model)
    analysis = comp.analysis
    z = np.zeros(analysis.z.shape[0])
    z[1 + 1:analysis.parameters_end] = parameter_vector(model, {})
    together = Evaluator(comp.outputs["m"], z)
    assert list(analysis.modes["m"].outputs) == ["gap", "near", "mix"]
    for name in ("gap", "near", "mix"):
        values = traj.output(name)[in_m]
        position = list(analysis.modes["m"].outputs).index(name)
        expected = []
        for k in np.flatnonzero(in_m):
            z[0], z[1] = traj.t[k], traj.x[k, 0]
            expected.append(together()[position])
        assert np.array_equal(values, expected)


def test_output_families_index_and_reduce(tmp_path):
    # The nearest of several points, through an output family and argmin.
    model = Automaton(
        name="nearest", states=["x"], discrete=["near"], params={"px": [2.0, 5.0, 9.0]},
        modes=[Mode("m", {"x": "1"}, outputs={"dist": {"foreach": {"k": "px"}, "value": "abs(x - px[k])"},
                                             "closest": "argmin(dist)", "gap": "min(dist, 100)"})],
        transitions=[Transition("m", "m", "abs(closest - near) > 0.5", {"near": "closest"}, label="switch")],
        initial={"mode": "m", "state": {"x": 0.0, "near": 0}})
    traj = hybrid.simulate(model, 10.0, rtol=1e-10)
    # The nearest point changes at the midpoints 3.5 and 7.
    assert np.allclose([jp.t for jp in traj.jumps], [3.5, 7.0], atol=1e-9)
    assert [jp.post["near"] for jp in traj.jumps] == [1.0, 2.0]
    assert np.allclose(traj.output("gap"), np.min(np.abs(traj.state("x")[:, None] - [2.0, 5.0, 9.0]), axis=1))
    hybrid.dump(model, tmp_path / "n.toml")
    back = hybrid.load(tmp_path / "n.toml")
    assert back == model and "foreach" in (tmp_path / "n.toml").read_text()
    with pytest.raises(ModelError, match="not a parameter array"):
        Automaton(name="bad", states=["x"], params={"q": 1.0},
                  modes=[Mode("m", {"x": "1"}, outputs={"d": {"foreach": {"k": "q"}, "value": "x"}})],
                  transitions=[], initial={"mode": "m", "state": {"x": 0.0}})


def van_der_pol(mu=1000.0):
    return Automaton(name="vdp", states=["x", "v"], discrete=["n"], params={"mu": mu},
                     modes=[Mode("m", {"x": "v", "v": "mu*(1 - x*x)*v - x"})],
                     transitions=[Transition("m", "m", "x <= 0", {"n": "n + 1"}, label="cross")],
                     initial={"mode": "m", "state": {"x": 2.0, "v": 0.0, "n": 0}})


def test_flow_jacobian_is_the_closed_form():
    from hybrid.compile import Evaluator, compiled

    x, v, mu = 1.5, 0.3, 1000.0
    z = np.array([0.0, x, v, 0.0, mu])
    jacobian = Evaluator(compiled(van_der_pol(mu)).flow_jacobian("m"), z)().T
    np.testing.assert_array_equal(jacobian, [[0.0, 1.0], [-2.0 * mu * x * v - 1.0, mu * (1.0 - x * x)]])


@pytest.mark.parametrize("base", ["Radau", "BDF", "LSODA"])
def test_implicit_methods_get_the_exact_jacobian(base):
    from scipy import integrate

    calls = {"jac": 0}

    class Counting(getattr(integrate, base)):
        def __init__(self, fun, t0, y0, t_bound, jac=None, **options):
            if jac is not None:
                def counted(t, y):
                    calls["jac"] += 1
                    return jac(t, y)
                options["jac"] = counted
            super().__init__(fun, t0, y0, t_bound, **options)

    model = van_der_pol()
    exact = hybrid.simulate(model, 3000.0, method=Counting, rtol=1e-6, atol=1e-9)
    assert calls["jac"] > 10  # the stiff relaxation phases do use it
    calls["jac"] = 0
    approximated = hybrid.simulate(model, 3000.0, method=Counting, rtol=1e-6, atol=1e-9,
                                   jacobian="finite-difference")
    assert calls["jac"] == 0
    # Same physics either way: the relaxation oscillation crosses x = 0 near t = 807 and 2421.
    assert len(exact.jumps) == len(approximated.jumps) == 2
    np.testing.assert_allclose([jp.t for jp in exact.jumps], [jp.t for jp in approximated.jumps], rtol=1e-6)
    with pytest.raises(ModelError, match="jacobian must be"):
        hybrid.simulate(model, 1.0, jacobian="numeric")


@pytest.mark.parametrize("method", ["RK45", "Radau", "BDF", "LSODA"])
def test_solver_statistics_are_those_of_solve_ivp(method):
    from scipy.integrate import solve_ivp

    model = one_mode({"x": "v", "v": "10*(1 - x*x)*v - x"}, {"x": 2.0, "v": 0.0})
    traj = hybrid.simulate(model, 30.0, method=method, rtol=1e-6, atol=1e-9, jacobian="finite-difference")
    reference = solve_ivp(lambda t, y: [y[1], 10.0 * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, 30.0), [2.0, 0.0],
                          method=method, rtol=1e-6, atol=1e-9)
    assert traj.stats["steps"] == len(reference.t) - 1
    assert (traj.nfev, traj.njev, traj.nlu) == (reference.nfev, reference.njev, reference.nlu)
    assert traj.nfev > 0 and (method == "RK45" or method == "LSODA" or traj.nlu > 0)


def test_the_mode_argument_starts_the_run_in_that_mode():
    """Found by mutmut (simulate's ``mode`` passed as None survived): started idle at 20 degrees,
    the room cools towards T_amb: x(t) = T_amb + (20 - T_amb) exp(-a t) until x = low."""
    model = thermostat.build()
    p = model.params
    traj = hybrid.simulate(model, 2.0, x0={"x": 20.0}, mode="idle", t_eval=[2.0], rtol=1e-11, atol=1e-12)
    assert traj.mode[0] == "idle" and not traj.jumps
    expected = p["T_amb"] + (20.0 - p["T_amb"]) * math.exp(-p["a"] * 2.0)
    assert abs(traj.x[-1][0] - expected) <= 1e-8


def test_the_zeno_horizon_option_reaches_the_detector():
    """Found by mutmut (zeno_horizon dropped survived): a wider horizon declares Zeno after
    fewer impacts, and every impact before it is the closed form's."""
    ball = bouncing_ball.build()
    counts = {}
    for horizon in (None, 1e-2, 1e-1):
        traj = hybrid.simulate(ball, 10.0, zeno_horizon=horizon)
        assert traj.status == 1  # zeno
        counts[horizon] = len(traj.jumps)
    assert counts[1e-1] < counts[1e-2] < counts[None]


def test_defaults_keep_no_dense_output_show_no_progress_and_stop_at_10000_jumps(capfd):
    """Found by mutmut (dense_output=True, progress=True and max_jumps=10001 as defaults
    survived): the documented defaults are behaviour, so they are tested as behaviour."""
    ball = bouncing_ball.build()
    traj = hybrid.simulate(ball, 1.0)
    with pytest.raises(ValueError, match="no dense output"):
        traj.resample(0.1)
    assert capfd.readouterr().err == ""
    clock = Automaton("clock", ["c"], {}, [Mode("m", {"c": "1"})],
                      [Transition("m", "m", "c >= 0.001", {"c": "0"}, label="tick")], {"mode": "m", "state": {"c": 0.0}})
    many = hybrid.simulate(clock, 20.0, method="RK23")
    assert len(many.jumps) == 10_000 and many.message and "jump" in many.message


def test_the_zeno_message_states_the_closed_form_accumulation_time():
    """Found by mutmut (the estimate printed as sign / estimate survived): the ball's
    accumulation time is t1 (1 + e) / (1 - e) with t1 = sqrt(2 h / g)."""
    import re

    ball = bouncing_ball.build()
    g, e = ball.params["g"], ball.params["e"]
    exact = math.sqrt(2 * 1.0 / g) * (1 + e) / (1 - e)
    traj = hybrid.simulate(ball, 10.0)
    estimate = float(re.search(r"accumulation estimated at t = ([0-9.eE+-]+)", traj.message).group(1))
    assert abs(estimate - exact) <= 1e-4 * exact


def test_an_event_reaching_zero_exactly_at_t_final_is_recorded_with_its_state():
    """Found by mutmut (the state dropped from the end-of-run event record survived, so the
    path was never run): x' = 1 from 0, event x - 2, t_final = 2, as solve_ivp counts it."""
    mode = Mode("m", {"x": "1"}, events=[hybrid.Event("x - 2", direction=1)])
    traj = hybrid.simulate(Automaton("e", ["x"], {}, [mode], [], {"mode": "m", "state": {"x": 0.0}}), 2.0)
    (record,) = traj.events
    assert record.t == 2.0 and record.direction == 1 and abs(record.state["x"] - 2.0) <= 1e-12


def test_a_backward_run_keeps_its_modes_on_the_dense_output():
    """Found by mutmut (the mode of mirrored segments set to None survived)."""
    traj = hybrid.simulate(thermostat.build(), (0.0, -3.0), dense_output=True)
    times, _, modes, _ = traj.resample(0.5)
    assert times[0] == -3.0 and times[-1] == 0.0 and set(modes) == {"heating"}


@pytest.mark.parametrize("method", ["LSODA", "RK45", "DOP853", "RK23", "Radau", "BDF"])
def test_record_only_events_and_a_guard_in_one_mode_are_both_found(method):
    """An event and a guard crossing in the same flow (x' = 1: the event x = 0.25 at t = 0.25,
    the guard x >= 1 at t = 1, then x := 0 and again): every crossing once, at its closed-form
    time (mutmut: the event tracking on the direct locating path was never run)."""
    mode = Mode("m", {"x": "1"}, events=[hybrid.Event("x - 0.25", direction=1)])
    model = Automaton("e", ["x"], {}, [mode], [Transition("m", "m", "x >= 1", {"x": "0"}, label="reset")],
                      {"mode": "m", "state": {"x": 0.0}})
    traj = hybrid.simulate(model, 2.5, method=method)
    assert [round(ev.t, 9) for ev in traj.events] == [0.25, 1.25, 2.25]
    assert [round(jp.t, 9) for jp in traj.jumps] == [1.0, 2.0]


@pytest.mark.parametrize("method", ["LSODA", "RK45", "DOP853", "RK23", "Radau", "BDF"])
def test_guards_written_with_if_else_fire_on_the_branch_that_holds(method):
    """x' = 1: '(x >= 0.8) if x >= 0.5 else (x >= 2)' holds first at x = 0.8 (its 'then'
    branch), '(x >= 2) if x < 0.5 else (x >= 0.7)' at x = 0.7 (its 'else' branch), on all
    methods (mutmut: the step check's reasoning about if-else conditions was never run)."""
    for guard, expected in (("(x >= 0.8) if x >= 0.5 else (x >= 2)", 0.8), ("(x >= 2) if x < 0.5 else (x >= 0.7)", 0.7)):
        model = Automaton("g", ["x"], {}, [Mode("m", {"x": "1"}), Mode("end", {}, terminal=True)],
                          [Transition("m", "end", guard, label="go")], {"mode": "m", "state": {"x": 0.0}})
        traj = hybrid.simulate(model, 2.0, method=method)
        assert abs(traj.jumps[0].t - expected) <= 1e-9, guard


def test_a_backward_run_records_its_events_with_their_jump_count():
    """mutmut (the j of a backward run's events set to None survived): x' = 1 from x(0) = 0
    back to t = -1 crosses x = -0.5 at t = -0.5, in flow interval j = 0."""
    mode = Mode("m", {"x": "1"}, events=[hybrid.Event("x + 0.5")])
    traj = hybrid.simulate(Automaton("b", ["x"], {}, [mode], [], {"mode": "m", "state": {"x": 0.0}}), (0.0, -1.0))
    (record,) = traj.events
    assert record.j == 0 and abs(record.t + 0.5) <= 1e-12 and record.mode == "m"
