"""The figures of docs/models.md, made by ``hybrid figures`` (or ``python -m models.figures``)."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

import hybrid  # noqa: E402
from models import bouncing_ball, sampled_data, thermostat  # noqa: E402
from models.plotting import save_figure  # noqa: E402


def ball_figure(out: Path) -> None:
    ball = bouncing_ball.build(e=0.8, height=1.0)
    traj = hybrid.simulate(ball, 5.0, rtol=1e-10, atol=1e-12, dense_output=True)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    traj.plot(["x"], ax=top)
    top.axvline(bouncing_ball.zeno_time(ball), color="C3", ls="--", label="Zeno time (closed form)")
    top.legend(loc="upper right")
    top.set_ylabel("height x [m]")
    top.set_title(f"Bouncing ball, e = 0.8: {len(traj.jumps)} bounces, termination '{traj.termination}', "
                  f"estimated Zeno time {traj.zeno_time:.5f} s")
    sim = np.array([jp.t for jp in traj.jumps])
    exact = np.array(bouncing_ball.impact_times(ball, len(sim)))
    bottom.semilogy(sim, np.maximum(np.abs(sim - exact), 1e-17), "o", ms=3)
    bottom.set_ylabel("|impact time - closed form| [s]")
    bottom.set_xlabel("t [s]")
    save_figure(fig, out / "bouncing_ball.png", dpi=110)


def thermostat_figure(out: Path) -> None:
    model = thermostat.build()
    traj = hybrid.simulate(model, 60.0, rtol=1e-10, atol=1e-12, dense_output=True)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    traj.plot(["x"], ax=ax)
    for level in (model.params["low"], model.params["high"]):
        ax.axhline(level, color="0.5", ls="--", lw=0.8)
    heating = [jp for jp in traj.jumps if jp.target == "heating"]
    ax.plot([jp.t for jp in heating], [jp.pre["x"] for jp in heating], "v", color="C3", label="switch on")
    ax.set_ylabel("temperature x [°C]")
    ax.set_title("Thermostat with hysteresis band [18, 22]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    save_figure(fig, out / "thermostat.png", dpi=110)


def sampled_figure(out: Path) -> None:
    model = sampled_data.build()
    traj = hybrid.simulate(model, 2.0, rtol=1e-11, atol=1e-13, dense_output=True)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    traj.plot(["x", "u"], ax=ax)
    k = np.arange(len(traj.jumps))
    ax.plot(k * model.params["dt"], sampled_data.samples(model, len(k)), "k.", label="exact discretisation")
    ax.set_title("Zero-order-hold feedback on x' = x + u, u = -3 x every 0.1 s")
    ax.legend(loc="lower right")
    save_figure(fig, out / "sampled_data.png", dpi=110)


def graphs(out: Path) -> None:
    for model in (bouncing_ball.build(), thermostat.build(), sampled_data.build()):
        hybrid.draw(model, str(out / f"graph_{model.name}.png"))


def make_all(out: Path) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for make in tqdm([ball_figure, thermostat_figure, sampled_figure, graphs], desc="model figures"):
        make(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "figures"))
    out = Path(parser.parse_args().out)
    make_all(out)
    print(f"figures written to {out}")


if __name__ == "__main__":
    main()
