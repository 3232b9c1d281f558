import csv
import math

from models.navigation.campaign import campaign, format_table, summarize


def test_campaign_is_reproducible_whatever_the_workers(tmp_path):
    one = campaign(4, n_obstacles=3, seed=5, workers=1, progress=False)
    two = campaign(4, n_obstacles=3, seed=5, workers=2, out=tmp_path, progress=False)
    assert one == two
    assert summarize(one) == summarize(two)
    assert len(list((tmp_path / "runs").glob("run_*.json"))) == 4
    with open(tmp_path / "runs.csv") as handle:
        written = list(csv.DictReader(handle))
    assert len(written) == 8
    assert {(int(r["run"]), r["adaptive"]) for r in written} == {(k, a) for k in range(4) for a in ("True", "False")}
    assert {int(r["seed"]) for r in written} == {5, 6, 7, 8}


def test_summary_gains_are_computed_from_pairs():
    rows = []
    for k, (with_af, without) in enumerate([(1.0, 2.0), (3.0, 4.0)]):
        for adaptive, value in ((True, with_af), (False, without)):
            rows.append({"run": k, "adaptive": adaptive, "reached": True, "collided": False, "outcome": "reached",
                         "time_to_target": 50.0, "I_v": value, "I_w": 2 * value, "switches": 3})
    table = summarize(rows)
    gain = table["gain_I_v"]
    assert math.isclose(gain["mean_of_per_run_gains"], (0.5 + 0.25) / 2)
    assert math.isclose(gain["ratio_of_means"], 1 - 4.0 / 6.0)
    assert table["paired_runs"] == 2 and table["with_af"]["success_rate"] == 1.0
    assert "gain I_w" in format_table(table)


def test_killed_campaign_resumes_to_the_identical_table(tmp_path):
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "study"
    command = [sys.executable, "-m", "models.navigation.campaign", "--runs", "10", "--obstacles", "3",
               "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    runs = out / "runs"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(runs.glob("run_*.json")) if runs.exists() else []) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = sorted(runs.glob("run_*.json"))
    assert 3 <= len(finished) < 10, "the campaign must be killed mid-way"
    before = {p.name: (p.stat().st_mtime_ns, json.loads(p.read_text())) for p in finished}  # none half-written
    assert not (out / "table.json").exists()
    resumed = campaign(10, n_obstacles=3, seed=0, workers=2, out=out, progress=False)
    for p in finished:
        assert p.stat().st_mtime_ns == before[p.name][0], "a finished run was recomputed"
    assert resumed == campaign(10, n_obstacles=3, seed=0, workers=1, progress=False)


def test_campaign_on_a_dask_local_cluster():
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        on_dask = campaign(4, n_obstacles=3, seed=2, scheduler=client, progress=False)
    assert on_dask == campaign(4, n_obstacles=3, seed=2, workers=1, progress=False)
