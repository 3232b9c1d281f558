"""A run's buffer and its modes' evaluators are kept for the next run of the same compiled
automaton (hybrid.workspace, which saves about 1 ms a run).  Nothing of one run may reach the
next: every run here is compared, to the bit, with the same run made with no workspace kept; and
runs in threads at once never share one."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import hybrid
from hybrid.compile import compiled
from hybrid import workspace
from hybrid.errors import SimulationError
from models import bouncing_ball, thermostat

from test_inputs_policy import switch, tank


def forget(model) -> None:
    """Drop the workspaces kept for ``model`` (vm and native views, forward and backward)."""
    for reverse in (False, True):
        comp = compiled(model, reverse=reverse)
        for view in (comp, comp._native):
            if view is not None:
                workspace.forget(view)


def kept(model) -> int:
    comp = compiled(model)
    return sum(workspace.kept(view) for view in (comp, comp._native) if view is not None)


def fingerprint(traj) -> tuple:
    return (traj.t.tobytes(), traj.x.tobytes(), [(jp.t, jp.label, tuple(jp.pre.items()), tuple(jp.post.items()))
                                                 for jp in traj.jumps], traj.message, dict(traj.stats))


def fresh(model, *args, **options):
    forget(model)
    return fingerprint(hybrid.simulate(model, *args, **options))


BALL = bouncing_ball.build()
THERMOSTAT = thermostat.build()

#: (model, t_span, options) run one after the other on the kept workspaces; each settles something a
#: run might leave behind: the compiled stepper's max_step, dense storage and crawl length, the
#: parameters, a backward run, the stepper driver's Jacobian counts, held inputs, a policy's slots.
SEQUENCE = [
    (BALL, 5.0, {"backend": "compiled", "max_step": 0.05}),
    (BALL, 5.0, {"backend": "compiled"}),
    (BALL, 5.0, {"backend": "compiled", "dense_output": True}),
    (BALL, 5.0, {"backend": "compiled", "t_eval": np.linspace(0.0, 5.0, 11)}),
    (BALL, 5.0, {"backend": "compiled"}),
    (BALL, 50.0, {"backend": "compiled"}),
    (BALL, 5.0, {"backend": "compiled", "params": {"e": 0.5}}),
    (BALL, 5.0, {"backend": "compiled"}),
    (BALL, (3.0, 0.0), {"x0": {"x": 0.3, "v": -2.0}}),
    (BALL, 3.0, {"x0": {"x": 0.3, "v": -2.0}}),
    (THERMOSTAT, 100.0, {"method": "LSODA"}),
    (THERMOSTAT, 100.0, {"method": "LSODA", "params": {"a": 0.3}}),
    (THERMOSTAT, 100.0, {"method": "Radau"}),
    (THERMOSTAT, 100.0, {"method": "Radau", "max_step": 1.0}),
    (tank(), 3.0, {"inputs": {"u": hybrid.Signal([0.0, 1.0], [0.5, 2.0])}}),
    (tank(), 3.0, {"inputs": {"u": hybrid.Signal([0.0, 2.0], [1.5, 0.25])}}),
    (switch(), 5.0, {"policy": [2.25]}),
    (switch(), 5.0, {"policy": "urgent"}),
    (switch(), 5.0, {"policy": "lazy"}),
]


def test_a_kept_workspace_gives_every_run_what_a_new_one_gives():
    expected = [fresh(model, span, **options) for model, span, options in SEQUENCE]
    for model, _, _ in SEQUENCE:
        forget(model)
    got = [fingerprint(hybrid.simulate(model, span, **options)) for model, span, options in SEQUENCE]
    assert kept(BALL) >= 2  # the vm's and the native view's: the runs above did reuse them
    for (model, span, options), a, b in zip(SEQUENCE, expected, got):
        assert a == b, (model.name, span, options)
    # the Jacobian counts are the run's own (a kept driver would count them into the run before)
    assert fresh(THERMOSTAT, 100.0, method="Radau")[-1]["exact_jacobians"] > 0


def test_a_failed_run_leaves_its_workspace_usable():
    expected = fresh(BALL, 5.0, backend="compiled")
    with pytest.raises(SimulationError):
        hybrid.simulate(BALL, 5.0, backend="compiled", max_steps=3)
    assert kept(BALL) >= 1
    assert fingerprint(hybrid.simulate(BALL, 5.0, backend="compiled")) == expected


def test_runs_in_threads_at_once_do_not_share_a_workspace():
    restitutions = [0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
    for backend in ("vm", "compiled"):
        expected = {e: fresh(BALL, 8.0, backend=backend, params={"e": e}) for e in restitutions}
        got: dict[float, list] = {e: [] for e in restitutions}
        start = threading.Barrier(len(restitutions))

        def worker(e: float) -> None:
            start.wait()
            for _ in range(5):
                got[e].append(fingerprint(hybrid.simulate(BALL, 8.0, backend=backend, params={"e": e})))

        threads = [threading.Thread(target=worker, args=(e,)) for e in restitutions]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        for e in restitutions:
            assert got[e] == [expected[e]] * 5, (backend, e)


def test_a_sweep_over_tolerances_keeps_a_bounded_number_of_workspaces():
    forget(BALL)
    for k in range(3 * workspace.Workspace.KEYS):
        hybrid.simulate(BALL, 2.0, rtol=10.0 ** -(3 + k / 4))
    assert len(vars(compiled(BALL))["_hybrid_workspaces"]) == workspace.Workspace.KEYS
    assert kept(BALL) == workspace.Workspace.KEYS


def test_a_refused_run_holds_no_workspace():
    """Found by a review: a run refused in its set-up (here an unknown mode) had taken a workspace
    and never gave it back."""
    forget(BALL)
    hybrid.simulate(BALL, 2.0)
    ((key, (kept_one,)),) = vars(compiled(BALL))["_hybrid_workspaces"].items()
    with pytest.raises(hybrid.ModelError, match="mode 'nowhere' does not exist"):
        hybrid.simulate(BALL, 2.0, mode="nowhere")
    assert vars(compiled(BALL))["_hybrid_workspaces"] == {key: [kept_one]}


def _simulate_in_child(queue) -> None:
    queue.put(len(hybrid.simulate(BALL, 3.0).jumps))


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs fork")
def test_a_process_forked_while_the_workspaces_are_locked_can_simulate():
    """Found by a review: a process forked while another thread held the workspaces' lock
    inherited it held, and its first run would wait for ever."""
    import multiprocessing

    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    with workspace._LOCK:
        child = context.Process(target=_simulate_in_child, args=(queue,))
        child.start()
    child.join(timeout=60)
    try:
        assert child.exitcode == 0 and queue.get(timeout=5) == len(hybrid.simulate(BALL, 3.0).jumps)
    finally:
        if child.is_alive():
            child.kill()
