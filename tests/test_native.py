"""simulate(..., backend="c"): the per-step functions compiled by the system's C compiler
(hybrid.native) give the virtual machine's results bit for bit, and fall back with a warning
where no compiler works (issue 16)."""

from __future__ import annotations


import numpy as np
import pytest

import hybrid
from hybrid import native
from hybrid.compile import compiled
from models import bouncing_ball, thermostat

needs_cc = pytest.mark.cc


@needs_cc
@pytest.mark.parametrize("build, t_final", [(bouncing_ball.build, 8.0), (thermostat.build, 60.0)],
                         ids=["bouncing_ball", "thermostat"])
def test_compiled_functions_give_the_same_run_bit_for_bit(build, t_final, tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRID_CACHE", str(tmp_path))
    model = build()
    # the compiled functions of this structure may have been loaded by another test from elsewhere
    monkeypatch.setattr(compiled(model), "_native", None)
    vm = hybrid.simulate(model, t_final)
    c = hybrid.simulate(model, t_final, backend="c")
    assert len(vm.jumps) > 5 and [jp.t for jp in vm.jumps] == [jp.t for jp in c.jumps]
    assert np.array_equal(vm.t, c.t) and np.array_equal(vm.x, c.x)
    assert list(tmp_path.glob("hybrid_*.so")), "the library is cached in HYBRID_CACHE"
    # a second automaton of the same structure loads the cached library (no new file)
    before = sorted(tmp_path.iterdir())
    hybrid.simulate(build().with_params(**{next(iter(model.params)): 1.01 * next(iter(model.params.values()))}), 1.0,
                    backend="c")
    assert sorted(tmp_path.iterdir()) == before


def test_without_a_compiler_the_run_falls_back_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRID_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    native._FAILED.clear()
    # a structure of its own (compiled functions are cached per structure)
    model = hybrid.Automaton("fallback", ["x"], {"k": 0.5}, [hybrid.Mode("m", {"x": "-k*x"})],
                             [hybrid.Transition("m", "m", "x <= 0.25", reset={"x": "1"})], {"mode": "m", "state": {"x": 1.0}})
    with pytest.warns(RuntimeWarning, match="backend='c' is not available .*no C compiler"):
        traj = hybrid.simulate(model, 10.0, backend="c")
    assert [jp.t for jp in traj.jumps] == [jp.t for jp in hybrid.simulate(model, 10.0).jumps] and len(traj.jumps) == 3
    assert not list(tmp_path.glob("*.so"))
    with pytest.raises(hybrid.ModelError, match="backend must be 'vm'"):
        hybrid.simulate(model, 1.0, backend="gpu")
