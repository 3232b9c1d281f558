import dataclasses
import json
import math

import networkx as nx
import pytest

import hybrid
from hybrid import Automaton, Mode, ModelError, Transition
from models import bouncing_ball, load_builtin, sampled_data, thermostat


def ball_kwargs(**changes):
    kwargs = dict(name="ball", states=["x", "v"], params={"g": 9.81, "e": 0.8},
                  modes=[Mode("fly", {"x": "v", "v": "-g"}, invariant="x >= 0")],
                  transitions=[Transition("fly", "fly", "x <= 0 and v < 0", {"v": "-e*v"}, label="bounce")],
                  initial={"mode": "fly", "state": {"x": 1.0, "v": 0.0}})
    kwargs.update(changes)
    return kwargs


@pytest.mark.parametrize("changes, pattern", [
    ({"modes": [Mode("fly", {"x": "w"})]}, r"mode 'fly', flow of 'x': unknown name: 'w' at column 1"),
    ({"modes": [Mode("fly", {"x": "v"}), Mode("fly", {"x": "v"})]}, "duplicate mode 'fly'"),
    ({"transitions": [Transition("fly", "land", "x <= 0")]}, "target mode 'land' does not exist"),
    ({"transitions": [Transition("air", "fly", "x <= 0")]}, "source mode 'air' does not exist"),
    ({"modes": [Mode("fly", {"z": "v"})]}, "flow: 'z' is not a declared state"),
    ({"transitions": [Transition("fly", "fly", "x <= 0", {"w": "0"})]}, "reset: 'w' is not a declared state"),
    ({"transitions": [Transition("fly", "fly", "x + 1")]}, "guard: 'x \\+ 1' is not a boolean condition"),
    ({"modes": [Mode("fly", {"x": "v"}, invariant="x")]}, "invariant: 'x' is not a boolean condition"),
    ({"params": {"g": None, "e": 0.8}}, "parameter 'g' has no value"),
    ({"params": {"g": math.inf, "e": 0.8}}, "parameter 'g': value inf is not finite"),
    ({"params": {"g": [1.0, math.nan], "e": 0.8}}, r"parameter 'g'\[1\]: value nan is not finite"),
    ({"initial": {"mode": "fly", "state": {"x": math.nan, "v": 0.0}}}, "initial.state 'x': value nan is not finite"),
    ({"initial": {"mode": "fly", "state": {"x": 1.0}}}, "initial.state: no value for v"),
    ({"initial": {"mode": "fall", "state": {"x": 1.0, "v": 0.0}}}, "initial: mode 'fall' does not exist"),
    ({"initial": {"mode": "fly", "state": {"x": 1.0, "v": 0.0, "q": 1.0}}}, "unknown state 'q'"),
    ({"states": ["x", "v", "x"]}, "duplicate name"),
    ({"params": {"x": 1.0, "g": 9.81, "e": 0.8}}, "declared twice"),
    ({"params": {"sin": 1.0, "g": 9.81, "e": 0.8}}, "'sin' is not usable"),
    ({"modes": [Mode("fly", {"x": "v", "v": "-g"}, outputs={"speed": "abs(v"})]}, "output 'speed': syntax error"),
    ({"modes": []}, "at least one mode"),
])
def test_validation_names_the_problem(changes, pattern):
    with pytest.raises(ModelError, match=pattern):
        Automaton(**ball_kwargs(**changes))


def test_transition_and_mode_check_their_own_fields():
    with pytest.raises(ModelError, match="priority must be an integer"):
        Transition("fly", "fly", "x <= 0", priority=1.5)
    with pytest.raises(ModelError, match="a guard is required"):
        Transition("fly", "fly", None)
    with pytest.raises(ModelError, match="mode name"):
        Mode("", {})
    with pytest.raises(ModelError, match="empty expression"):
        Mode("m", {"x": "  "})


def test_model_error_is_a_value_error():
    assert issubclass(ModelError, ValueError)


def test_discrete_states_cannot_flow_and_must_be_integers():
    base = dict(name="d", states=["x"], discrete=["i"], params={"h": [1.0, 2.0]},
                transitions=[], initial={"mode": "m", "state": {"x": 0.0, "i": 0}})
    with pytest.raises(ModelError, match="discrete state 'i' cannot flow"):
        Automaton(modes=[Mode("m", {"i": "1"})], **base)
    with pytest.raises(ModelError, match="needs an integer"):
        Automaton(modes=[Mode("m", {"x": "h[i]"})], **{**base, "initial": {"mode": "m", "state": {"x": 0, "i": 0.5}}})
    with pytest.raises(ModelError, match="must be indexed"):
        Automaton(modes=[Mode("m", {"x": "h"})], **base)
    with pytest.raises(ModelError, match="outside 0..1"):
        Automaton(modes=[Mode("m", {"x": "h[2]"})], **base)


def test_foreach_must_range_over_an_array():
    kwargs = ball_kwargs(transitions=[Transition("fly", "fly", "x <= g", foreach={"j": "g"})])
    with pytest.raises(ModelError, match="not a parameter array"):
        Automaton(**kwargs)
    with pytest.raises(ModelError, match="foreach index"):
        Transition("a", "b", "True", foreach={"pi": 3})


def test_automata_are_values():
    a, b = Automaton(**ball_kwargs()), Automaton(**ball_kwargs())
    assert a == b and hash(a) == hash(b)
    c = a.with_params(e=0.5)
    assert c != a and c.params["e"] == 0.5 and a.params["e"] == 0.8
    with pytest.raises(ModelError, match="unknown parameter"):
        a.with_params(k=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "other"
    with pytest.raises(TypeError):
        a.params["e"] = 1.0
    assert a.with_initial(x=2.0).initial["state"]["x"] == 2.0


ALL_MODELS = [bouncing_ball.build(), load_builtin("bouncing_ball"), thermostat.build(), sampled_data.build()]


@pytest.mark.parametrize("model", ALL_MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_exact_round_trip_through_files(model, suffix, tmp_path):
    path = tmp_path / f"model{suffix}"
    hybrid.dump(model, path)
    back = hybrid.load(path)
    assert back == model
    assert back.to_dict() == model.to_dict()
    hybrid.dump(back, tmp_path / f"again{suffix}")
    assert (tmp_path / f"again{suffix}").read_text() == path.read_text()


def test_round_trip_keeps_arrays_discrete_and_families(tmp_path):
    model = Automaton(name="family", states=["x"], discrete=["k"], params={"c": [0.1, 1 / 3, 2.0]},
                      modes=[Mode("m", {"x": "1"}, outputs={"next": "c[k] if k < 3 else 99"})],
                      transitions=[Transition("m", "m", "x >= c[j] and k == j", {"k": "j + 1"}, priority=2,
                                              label="pass", foreach={"j": "c"})],
                      initial={"mode": "m", "state": {"x": 0.0, "k": 0}})
    for suffix in (".toml", ".json"):
        hybrid.dump(model, tmp_path / f"f{suffix}")
        assert hybrid.load(tmp_path / f"f{suffix}") == model
    assert model.params["c"][1] == 1 / 3


def test_python_and_file_ball_have_the_same_structure():
    py, toml = bouncing_ball.build(), load_builtin("bouncing_ball")
    assert py.states == toml.states and dict(py.params) == dict(toml.params)
    assert [m.name for m in py.modes] == [m.name for m in toml.modes]


def test_model_file_code_is_never_run(tmp_path):
    marker = tmp_path / "pwned"
    bad = tmp_path / "evil.toml"
    bad.write_text(f'''
name = "evil"
states = ["x"]
[initial]
mode = "m"
state = {{ x = 0.0 }}
[[modes]]
name = "m"
flow = {{ x = "__import__('os').system('touch {marker}')" }}
''')
    with pytest.raises(ModelError) as info:
        hybrid.load(bad)
    message = str(info.value)
    assert str(bad) in message and "flow of 'x'" in message and "__import__" in message
    assert not marker.exists()


@pytest.mark.parametrize("text, pattern", [
    ('name = "x"\n', "missing key 'states'"),
    ('name = "x"\nstates = ["x"]\nbogus = 1\n[initial]\nmode="m"\n[[modes]]\nname="m"\n', "unknown key"),
    ('name = "x"\nstates = ["x"]\n[initial]\nmode="m"\nstate={x=0.0}\n[[modes]]\nname="m"\nflow={x="y"}\n',
     r"m.toml: mode 'm', flow of 'x': unknown name: 'y' at column 1"),
    ('name = "x"\nstates = ["x"]\n[initial]\nmode="m"\nstate={x=0.0}\n[[modes]]\nname="m"\n[[transitions]]\nsource="m"\n',
     r"transitions\[0\]: missing target, guard"),
    ("name = ", "not valid TOML"),
])
def test_file_errors_name_file_and_key(tmp_path, text, pattern):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ModelError, match=pattern) as info:
        hybrid.load(path)
    assert str(path) in str(info.value)


def test_bad_json_and_extension(tmp_path):
    (tmp_path / "m.json").write_text("{ not json")
    with pytest.raises(ModelError, match="not valid JSON"):
        hybrid.load(tmp_path / "m.json")
    with pytest.raises(ModelError, match="model files are .toml, .json or SpaceEx .xml"):
        hybrid.load(tmp_path / "m.yaml")
    with pytest.raises(ModelError, match="cannot read"):
        hybrid.load(tmp_path / "missing.toml")


def test_graph_has_modes_and_transitions_with_attributes():
    g = thermostat.build().graph()
    assert isinstance(g, nx.MultiDiGraph)
    assert set(g.nodes) == {"heating", "idle"}
    assert g.nodes["heating"]["initial"] and not g.nodes["idle"]["initial"]
    (u, v, data), = [(u, v, d) for u, v, d in g.edges(data=True) if d["label"] == "switch off"]
    assert (u, v) == ("heating", "idle") and data["guard"] == "x >= high" and data["priority"] == 0
    ball = bouncing_ball.build().graph()
    (_, _, data), = ball.edges(data=True)
    assert data["reset"] == {"v": "-(e*v)"}


def test_family_is_one_edge_in_the_graph():
    model = Automaton(name="f", states=["x"], params={"c": [1.0] * 100},
                      modes=[Mode("a", {"x": "1"}), Mode("b", {})],
                      transitions=[Transition("a", "b", "x >= c[j]", foreach={"j": "c"}, label="hit")],
                      initial={"mode": "a", "state": {"x": 0.0}})
    assert model.graph().number_of_edges() == 1
    dot = hybrid.to_dot(model)
    assert "for j in c" in dot and dot.count("->") == 2


def test_dot_and_drawing(tmp_path):
    dot = hybrid.to_dot(thermostat.build())
    assert dot.startswith('digraph "thermostat"') and '"heating" -> "idle"' in dot and "x >= high" in dot
    hybrid.draw(thermostat.build(), str(tmp_path / "g.png"))
    assert (tmp_path / "g.png").stat().st_size > 1000


def test_to_dict_is_json_serialisable():
    for model in ALL_MODELS:
        assert json.loads(json.dumps(model.to_dict())) == model.to_dict()


def test_automata_pickle_as_plain_data():
    import pickle

    model = thermostat.build()
    hybrid.simulate(model, 1.0)  # fills the compiled cache, which must not travel
    back = pickle.loads(pickle.dumps(model))
    assert back == model and "compiled" not in back._cache


def test_notebook_reprs():
    assert "thermostat" in thermostat.build()._repr_markdown_()
    assert thermostat.build()._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"
