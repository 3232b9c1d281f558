"""The tables and figures of docs/performance.md, "The compiled stepper" and "Campaign
throughput", from the benchmark results (results/compiled.json of benchmarks/compiled.py,
results/campaign.json of benchmarks/campaign.py); tests/test_docs.py checks the page against
the same files.

    python docs/scripts/performance_tables.py
"""

import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[2] / "results"


def worst_speedup(row: dict) -> float:
    """The smaller speed-up against the two hand loops of equal accuracy: issue 16's 5× is met
    when it is at least 5."""
    return min(row["speedup_vs_hand_RK45"], row["speedup_vs_hand_LSODA_equal"])


def margin(row: dict) -> float:
    """How far, in per cent, the worse speed-up of equal accuracy is above 5×."""
    return 100.0 * (worst_speedup(row) / 5.0 - 1.0)


def compiled_tables(data: dict) -> str:
    rows = "\n".join(
        f"| {r['problem']} | {1e3 * r['compiled_seconds']:.1f} | {1e3 * r['hand_RK45_seconds']:.1f} | "
        f"**{r['speedup_vs_hand_RK45']:.2f}** | {r['hand_LSODA_equal_rtol']:.0e} | "
        f"{1e3 * r['hand_LSODA_equal_seconds']:.1f} | **{r['speedup_vs_hand_LSODA_equal']:.2f}** | "
        f"{1e3 * r['hand_LSODA_seconds']:.1f} | {r['speedup_vs_hand_LSODA']:.2f} | {r['compiled_error']:.1e} | "
        f"{r['hand_RK45_error']:.1e} | {r['hand_LSODA_equal_error']:.1e} | {r['hand_LSODA_error']:.1e} |"
        for r in data["rows"])
    nav = data["navigation"]
    ball, therm = (next(r for r in data["rows"] if r["problem"].startswith(name)) for name in ("ball", "thermostat"))
    margins = {"ball": margin(ball), "thermostat": margin(therm)}
    return f"""repeats {data['repeats']}, rtol {data['rtol']:g}, atol {data['atol']:g}, navigation repeats {nav['repeats']}

{rows}

| {nav['scipy_path_seconds']:.3f} | {nav['compiled_functions_seconds']:.3f} | {nav['compiled_seconds']:.3f} | **{nav['speedup_vs_scipy_path']:.2f}** | {nav['speedup_vs_compiled_functions']:.2f} | {nav['jump_time_difference_vs_rk45']:.1e} s |

thermostat {therm['speedup_vs_hand_RK45']:.1f}× RK45, {therm['speedup_vs_hand_LSODA_equal']:.1f}× LSODA equal, \
{therm['speedup_vs_hand_LSODA']:.1f}× LSODA same tolerances; ball {ball['speedup_vs_hand_RK45']:.1f}×, \
{ball['speedup_vs_hand_LSODA_equal']:.1f}× ({ball['speedup_vs_hand_LSODA']:.1f}×); margins above 5×: ball {margins['ball']:.0f} %, thermostat {margins['thermostat']:.0f} %; \
ball {ball['steps']} steps for {ball['events']} bounces"""


def campaign_tables(data: dict) -> str:
    rows = "\n".join(f"| {r['backend']} | {r['configuration']} | {r['seconds']:.2f} | {r['runs_per_s']:.2f} | "
                     f"{r['runs_per_s_per_core']:.2f} | {r['speedup']:.2f} |" for r in data["rows"])
    study = data["study_seconds"]
    runs = data["study_runs"]
    return f"""runs {data['runs']}, repeats {data['repeats']}

{rows}

| seconds | {study['vm']:.1f} | {study['compiled']:.1f} |
| each run | {', '.join(f'{s:.1f}' for s in runs['vm'])} | {', '.join(f'{s:.1f}' for s in runs['compiled'])} |

study {study['compiled']:.1f} s against {study['vm']:.1f} s, {data['study_speedup']:.2f}× faster"""


if __name__ == "__main__":
    print(compiled_tables(json.loads((RESULTS / "compiled.json").read_text())))
    print()
    print(campaign_tables(json.loads((RESULTS / "campaign.json").read_text())))
