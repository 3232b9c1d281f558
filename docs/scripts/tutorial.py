"""Build the tutorial notebook (docs/tutorial.ipynb), execute it, and render it as the
docs page docs/tutorial.md with its figures (docs/figures/tutorial_*.png).

    python docs/scripts/tutorial.py            # execute and write both
    python docs/scripts/tutorial.py --check    # render the committed notebook, compare with the page

tests/test_docs.py executes the notebook afresh (nbclient, an IPython kernel) and checks
that the page is what the committed, executed notebook renders to.
"""

from __future__ import annotations

import argparse
import base64
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
NOTEBOOK = DOCS / "tutorial.ipynb"
PAGE = DOCS / "tutorial.md"

CELLS = [
    ("markdown", """# Tutorial: a model from declaration to proof

This page is an executed notebook (`docs/tutorial.ipynb`; `python docs/scripts/tutorial.py`
runs it again). It declares a bouncing ball, simulates it, plots it, checks it against its closed
form, sweeps a parameter, proves energy does not grow, draws its mode graph, and composes it
with a clock."""),
    ("markdown", """## Declare

A hybrid automaton is a value: states, parameters, modes (flow, invariant), transitions
(guard, reset), an initial mode and state. Expressions are text, parsed by a whitelist."""),
    ("code", """import hybrid

ball = hybrid.Automaton(
    name="ball",
    states=["x", "v"],
    params={"g": 9.81, "e": 0.8},
    modes=[hybrid.Mode("flight", flow={"x": "v", "v": "-g"}, invariant="x >= 0")],
    transitions=[hybrid.Transition("flight", "flight", guard="x <= 0 and v < 0",
                                   reset={"v": "-e*v"}, label="bounce")],
    initial={"mode": "flight", "state": {"x": 1.0, "v": 0.0}},
)
ball"""),
    ("markdown", """The same model is a data file (TOML or JSON), read back exactly; nothing in a file is
ever executed."""),
    ("code", """hybrid.dump(ball, "ball.toml")
assert hybrid.load("ball.toml") == ball
print(open("ball.toml").read())"""),
    ("markdown", """## Simulate

`hybrid.simulate` locates every guard crossing and detects the Zeno accumulation of
bounces. The closed form of the accumulation time is t1 (1 + e)/(1 − e), t1 = √(2h/g)."""),
    ("code", """import math

traj = hybrid.simulate(ball, 10.0, rtol=1e-10, atol=1e-12, dense_output=True)
t1 = math.sqrt(2 * 1.0 / 9.81)
print(traj.termination)
print(f"Zeno time {traj.zeno_time:.6f}, closed form {t1 * 1.8 / 0.2:.6f}")
print(f"first impact t = {traj.jumps[0].t:.9f} (closed form {t1:.9f})")"""),
    ("markdown", """## Plot

The plot is drawn from the dense output (smooth parabolas), each jump once, the Zeno time
marked."""),
    ("code", """ax = traj.plot()"""),
    ("markdown", """## Sweep a parameter

`hybrid.sweep.sweep` runs a grid of parameter values (on all cores by default; resumable
in a folder, like a campaign) and returns one row per point."""),
    ("code", """import matplotlib.pyplot as plt
from hybrid.sweep import sweep

rows = sweep(ball, {"e": [0.5, 0.6, 0.7, 0.8, 0.9]}, 30.0, workers=1, progress=False,
             method="RK45", rtol=1e-10, atol=1e-12)
fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
es = [row["e"] for row in rows]
ax.plot(es, [row["zeno_time"] for row in rows], "o", label="simulated")
ax.plot(es, [t1 * (1 + e) / (1 - e) for e in es], "-", lw=0.8, label="closed form")
ax.set_xlabel("restitution e")
ax.set_ylabel("Zeno time [s]")
ax.legend()
print(max(abs(row["zeno_time"] - t1 * (1 + row["e"]) / (1 - row["e"])) for row in rows) < 1e-8)"""),
    ("markdown", """## Verify

Structural checks (unreachable modes, dead ends, overlapping guards, Zeno candidates), then
a proof by interval branch and bound: the energy g x + v²/2 does not grow in flight
(V' ≤ 0) nor at a bounce (V(reset(x)) ≤ V(x)), for every point of the box. The certificate is
re-checked box by box with another interval library."""),
    ("code", """from verification import check_certificate, check_structure, prove_lyapunov

print(check_structure(ball).ok)
energy = prove_lyapunov(ball, "g*x + v**2/2", {"x": (0, 10), "v": (-15, 15)}, strict=False)
for finding in energy.findings:
    print(finding.outcome, "-", finding.subject)
print("certificate checked:", check_certificate(ball, energy.certificate).ok)"""),
    ("markdown", """## The mode graph

What the Graphviz DOT holds (flows, invariant, guard, reset, the initial arrow), drawn with
matplotlib here (`hybrid.draw(ball, "ball.png")` uses Graphviz when it is installed)."""),
    ("code", """from hybrid.graph import draw_figure

fig = draw_figure(ball)"""),
    ("markdown", """## Compose

`hybrid.compose` puts automata in parallel: transitions sharing a label fire together,
the others interleave, and each state belongs to the component that flows it. The product is an
ordinary automaton. Here the ball runs beside a clock that ticks every second."""),
    ("code", """clock = hybrid.Automaton("clock", ["c"], {}, [hybrid.Mode("wait", {"c": "1"})],
                         [hybrid.Transition("wait", "wait", "c >= 1", reset={"c": "0"}, label="tick")],
                         {"mode": "wait", "state": {"c": 0.0}})
both = hybrid.compose(ball, clock)
run = hybrid.simulate(both, 3.0, rtol=1e-10, atol=1e-12)
print([m.name for m in both.modes])
print([(round(jump.t, 6), jump.label) for jump in run.jumps])"""),
]


def build_notebook():
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    for kind, source in CELLS:
        nb.cells.append(nbformat.v4.new_markdown_cell(source) if kind == "markdown" else
                        nbformat.v4.new_code_cell(source))
    return nb


def execute(nb, timeout: int = 600):
    """Run every cell in a fresh IPython kernel, in a scratch folder (ball.toml goes there)."""
    import os

    from nbclient import NotebookClient

    # The kernel inherits the environment: MPLBACKEND=Agg (set by CI) would keep the figures
    # out of the notebook, which shows them inline.
    backend = os.environ.pop("MPLBACKEND", None)
    try:
        with tempfile.TemporaryDirectory() as folder:
            NotebookClient(nb, timeout=timeout, kernel_name="python3",
                           resources={"metadata": {"path": folder}}).execute()
    finally:
        if backend is not None:
            os.environ["MPLBACKEND"] = backend
    return nb


def render(nb) -> tuple[str, dict[str, bytes]]:
    """The page's Markdown and its figures (file name -> PNG bytes)."""
    parts, figures = [], {}
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            parts.append(cell.source)
            continue
        parts.append(f"```python\n{cell.source}\n```")
        for output in cell.get("outputs", []):
            if output.output_type == "stream":
                parts.append(f"```text\n{output.text.rstrip()}\n```")
            elif output.output_type in ("display_data", "execute_result"):
                data = output.get("data", {})
                if "text/markdown" in data:
                    parts.append(data["text/markdown"])
                elif "image/png" in data:
                    name = f"tutorial_{len(figures) + 1}.png"
                    figures[name] = base64.b64decode(data["image/png"])
                    parts.append(f"![figure {len(figures)}](figures/{name})")
                elif "text/plain" in data and output.output_type == "execute_result":
                    parts.append(f"```text\n{data['text/plain']}\n```")
            elif output.output_type == "error":
                raise RuntimeError(f"the notebook failed: {output.ename}: {output.evalue}")
    return "\n\n".join(parts) + "\n", figures


def main() -> int:
    import nbformat

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare the page with the committed notebook")
    args = ap.parse_args()
    if args.check:
        page, figures = render(nbformat.read(NOTEBOOK, as_version=4))
        ok = page == PAGE.read_text() and all((DOCS / "figures" / n).read_bytes() == b for n, b in figures.items())
        print("the page is the notebook" if ok else "docs/tutorial.md differs from docs/tutorial.ipynb")
        return 0 if ok else 1
    nb = execute(build_notebook())
    nbformat.write(nb, NOTEBOOK)
    page, figures = render(nb)
    PAGE.write_text(page)
    for name, data in figures.items():
        (DOCS / "figures" / name).write_bytes(data)
    print(f"wrote {NOTEBOOK}, {PAGE} and {len(figures)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
