import csv
import math

from models.navigation.campaign import campaign, format_table, summarize


def test_campaign_is_reproducible_whatever_the_workers(tmp_path):
    one = campaign(4, n_obstacles=3, seed=5, workers=1, progress=False)
    two = campaign(4, n_obstacles=3, seed=5, workers=2, out=tmp_path / "runs.csv", progress=False)
    assert one == two
    assert summarize(one) == summarize(two)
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
