"""The study tables of docs/navigation.md, rendered from results/ (issue 12: the docs cannot
drift from the data).

    python docs/scripts/study_tables.py            # print the blocks
    python docs/scripts/study_tables.py --write    # replace them in docs/navigation.md and navigation_beyond.md

Each block sits between ``<!-- generated: NAME -->`` and ``<!-- /generated -->`` in the page;
tests/test_docs.py checks that the page holds exactly what this script renders.  Sources:
results/study_*/table.json and runs.csv (the campaigns) and results/safety_summary.json
(docs/scripts/safety_study.py).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
PAGE = ROOT / "docs" / "navigation.md"
BLOCK = re.compile(r"(<!-- generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /generated -->)", re.S)


def _table(folder: str) -> dict:
    return json.loads((ROOT / "results" / folder / "table.json").read_text())["table"]


def _rows(folder: str) -> list[dict]:
    with open(ROOT / "results" / folder / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def study_table(folders: dict[str, str]) -> str:
    """Side by side: for each named study, with and without the adaptive function."""
    tables = {name: _table(folder) for name, folder in folders.items()}
    head = "| | " + " | ".join(f"{name}, with AF | {name}, without AF" for name in tables) + " |"
    lines = [head, "|---|" + "---:|" * (2 * len(tables))]
    rows = [("success rate (reached, no collision)", "success_rate", "{:.3f}"), ("collisions", "collisions", "{}"),
            ("timeouts (200 s)", "timeouts", "{}"), ("stuck (Zeno or max_jumps)", "stuck", "{}"),
            ("mean time to target [s]", "mean_time_to_target", "{:.2f}"),
            ("mean I_v (runs that succeeded)", "mean_I_v", "{:.3f}"),
            ("mean I_w (runs that succeeded)", "mean_I_w", "{:.2f}"), ("mean switches", "mean_switches", "{:.1f}"),
            ("mean min clearance [m]", "mean_min_clearance", "{:.3f}")]
    for label, key, fmt in rows:
        cells = [fmt.format(t[arm][key]) for t in tables.values() for arm in ("with_af", "without_af")]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def gains_table(folders: dict[str, str]) -> str:
    lines = ["| study | paired runs | I_v: mean of per-run gains | I_v: ratio of means | I_w: mean of per-run gains "
             "| I_w: ratio of means |", "|---|---:|---|---|---|---|"]
    for name, folder in folders.items():
        t = _table(folder)
        cells = []
        for ind in ("gain_I_v", "gain_I_w"):
            g = t[ind]
            cells.append(f"**{_pct(g['mean_of_per_run_gains'])}** (95 % CI {_pct(g['ci95'][0])} to {_pct(g['ci95'][1])})")
            cells.append(f"{_pct(g['ratio_of_means'])} ({_pct(g['ratio_ci95'][0])} to {_pct(g['ratio_ci95'][1])})")
        lines.append(f"| {name} | {t['paired_runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def safety_block() -> str:
    s = json.loads((ROOT / "results" / "safety_summary.json").read_text())
    lines = ["| safety mode on | safe, with AF | safe, without AF | paper, with AF | paper, without AF |",
             "|---|---:|---:|---:|---:|"]
    arms = [(r, a) for r in ("safe", "paper") for a in ("with_af", "without_af")]
    for label, key, fmt in (("collisions", "collisions", "{}"), ("success rate", "success_rate", "{:.3f}"),
                            ("environments with a collision-free path", "feasible", "{}"),
                            ("success rate among them", "success_among_feasible", "{:.3f}"),
                            ("timeouts", "timeouts", "{}"), ("stuck", "stuck", "{}")):
        lines.append(f"| {label} | " + " | ".join(fmt.format(s[r][a][key]) for r, a in arms) + " |")
    p = s["paper"]
    lines.append("")
    lines.append(f"Paper rules: {p['collide_in_both']} environments collide both with and without the adaptive "
                 f"function; {len(p['collide_only_with_af'])} only with it (seeds "
                 f"{', '.join(map(str, p['collide_only_with_af'])) or 'none'}) and "
                 f"{len(p['collide_only_without_af'])} only without it (seeds "
                 f"{', '.join(map(str, p['collide_only_without_af'])) or 'none'}).")
    return "\n".join(lines)


def smoother_share(folder: str) -> str:
    rows = _rows(folder)
    pairs: dict[str, dict[str, dict]] = {}
    for r in rows:
        pairs.setdefault(r["run"], {})[r["adaptive"]] = r
    both = [p for p in pairs.values() if len(p) == 2 and all(x["reached"] == "True" and x["collided"] == "False"
                                                            for x in p.values())]
    v = sum(float(p["True"]["I_v"]) < float(p["False"]["I_v"]) for p in both) / len(both)
    w = sum(float(p["True"]["I_w"]) < float(p["False"]["I_w"]) for p in both) / len(both)
    neg = {flag: [float(r["negative_v_fraction"]) for r in rows if r["adaptive"] == flag] for flag in ("True", "False")}
    return (f"The adaptive function makes v smoother in {100 * v:.0f} % and w smoother in {100 * w:.0f} % of the "
            f"{len(both)} paired runs. v < 0 (|θ_e| > π/2, the law kept as written, spec §5) happens in "
            f"{sum(x > 0 for x in neg['True'])} of the {len(neg['True'])} runs with the adaptive function "
            f"({100 * sum(neg['True']) / len(neg['True']):.2f} % of the time on average) and in "
            f"{sum(x > 0 for x in neg['False'])} without it ({100 * sum(neg['False']) / len(neg['False']):.2f} %).")


def two_arms(folder: str, labels: tuple[str, str], title: str) -> str:
    """One study's two arms side by side (docs/navigation_beyond.md)."""
    t = _table(folder)
    rows = [("success rate", "success_rate", "{:.3f}"), ("collisions (against the true ellipses)" if "perceived" in
            folder else "collisions", "collisions", "{}"), ("timeouts", "timeouts", "{}"),
            ("stuck", "stuck", "{}"), ("mean time to target [s]", "mean_time_to_target", "{:.2f}"),
            ("mean path length [m]", "mean_path_length", "{:.2f}"),
            ("mean min clearance [m]", "mean_min_clearance", "{:.3f}"),
            ("mean I_v (runs that succeeded)", "mean_I_v", "{:.3f}"),
            ("mean I_w (runs that succeeded)", "mean_I_w", "{:.2f}"), ("mean switches", "mean_switches", "{:.1f}")]
    lines = [f"| {title} | {labels[0]} | {labels[1]} |", "|---|---:|---:|"]
    for label, key, fmt in rows:
        lines.append(f"| {label} | {fmt.format(t['with_af'][key])} | {fmt.format(t['without_af'][key])} |")
    return "\n".join(lines)


def gains_sentence(folder: str, what: str) -> str:
    t = _table(folder)
    parts = []
    for ind in ("I_v", "I_w"):
        g = t[f"gain_{ind}"]
        parts.append(f"{ind} {_pct(g['mean_of_per_run_gains'])} (95 % CI {_pct(g['ci95'][0])} to {_pct(g['ci95'][1])}) "
                     f"as mean of per-run gains, {_pct(g['ratio_of_means'])} ({_pct(g['ratio_ci95'][0])} to "
                     f"{_pct(g['ratio_ci95'][1])}) as ratio of means")
    return f"Gains of {what} over the {t['paired_runs']} environments where both succeed: " + "; ".join(parts) + "."


BLOCKS = {
    "study": lambda: study_table({"safe": "study_safe", "paper": "study_safety"}),
    "gains": lambda: gains_table({"safe rules, safety on": "study_safe", "paper rules, safety on": "study_safety",
                                  "paper rules, safety off": "study_nosafety"}),
    "safety": safety_block,
    "smoother": lambda: smoother_share("study_safe"),
    "planned": lambda: two_arms("study_planned", ("planned", "reactive"), "1000 environments, safety on"),
    "planned-gains": lambda: gains_sentence("study_planned", "the planned mode"),
    "moving": lambda: two_arms("study_moving", ("with AF", "without AF"), "300 environments, 30 % moving, safety on"),
    "moving-gains": lambda: gains_sentence("study_moving", "the adaptive function"),
    "perceived": lambda: two_arms("study_perceived", ("perceived", "known"), "150 environments"),
    "perceived-gains": lambda: gains_sentence("study_perceived", "perceived over known obstacles"),
}
PAGES = {"navigation.md": ("study", "gains", "safety", "smoother"),
         "navigation_beyond.md": ("planned", "planned-gains", "moving", "moving-gains", "perceived", "perceived-gains")}


def render(name: str) -> str:
    return BLOCKS[name]().rstrip("\n") + "\n"


def rewrite(text: str) -> str:
    return BLOCK.sub(lambda m: m.group(1) + render(m.group("name")) + m.group(4), text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    if args.write:
        for name in PAGES:
            page = ROOT / "docs" / name
            page.write_text(rewrite(page.read_text()))
            print(f"rewrote the generated blocks of {page}")
    else:
        for name in BLOCKS:
            print(f"<!-- generated: {name} -->\n{render(name)}<!-- /generated -->\n")


if __name__ == "__main__":
    main()
