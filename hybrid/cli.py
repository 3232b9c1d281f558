"""The ``hybrid`` command: the one composition root (it may import every package).

Errors are one line on stderr with exit code 2 (``--verbose`` shows the traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import hybrid
from hybrid import cli_options as read
from hybrid.cli_text import EXAMPLES, NAVIGATE_FIELDS


def _resolve(model: str) -> hybrid.Automaton:
    path = Path(model)
    if path.suffix.lower() in (".toml", ".json", ".xml") or path.exists():
        return hybrid.load(path)
    from models import load_builtin

    return load_builtin(model)


def _format_state(state: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.10g}" for k, v in state.items())


IMAGE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")


def _check_outputs(args: argparse.Namespace, flags: tuple[str, ...]) -> None:
    """Refuse before the run an output file whose folder does not exist, or a plot whose
    extension names no image format."""
    for flag in flags:
        target = getattr(args, flag.replace("-", "_"), None)
        if target and not Path(target).resolve().parent.is_dir():
            raise hybrid.ModelError(f"--{flag} {target}: the folder does not exist")
        if target and Path(target).is_dir():
            raise hybrid.ModelError(f"--{flag} {target}: is a folder; give a file name")
        if target and flag == "plot" and Path(target).suffix.lower() not in IMAGE_SUFFIXES:
            raise hybrid.ModelError(f"--plot {target}: use an image file ({', '.join(IMAGE_SUFFIXES)})")


def _simulate_options(args: argparse.Namespace) -> dict:
    from .run import default_method

    # named in the options (a sweep's manifest records it, as it did before the default depended
    # on the backend)
    options = {"method": args.method or default_method(args.backend), "rtol": args.rtol, "atol": args.atol,
               "max_jumps": args.max_jumps,
               "jacobian": args.jacobian, "ties": args.ties, "policy": read.parse_policy(args.policy),
               "backend": args.backend}
    if args.max_step is not None:
        options["max_step"] = args.max_step
    return options


def cmd_simulate(args: argparse.Namespace) -> int:
    _check_outputs(args, ("plot", "json", "csv"))
    model = _resolve(args.model)
    params = dict(read.parse_param(p) for p in args.param)
    if params:
        model = model.with_params(**params)
    pairs = [read.parse_assignment("--x0", item) for item in args.x0]
    twice = sorted({name for name, _ in pairs if [n for n, _ in pairs].count(name) > 1})
    if twice:
        raise hybrid.ModelError(f"--x0: '{twice[0]}' is given twice")
    x0 = dict(pairs) or None
    options = dict(_simulate_options(args), progress=sys.stderr.isatty(), x0=x0, mode=args.mode,
                   dense_output=args.dense or bool(args.plot), inputs=read.parse_inputs(args.input, args.hold) or None)
    if args.t_eval:
        options["t_eval"] = read.parse_times(args.t_eval)
    try:
        traj = hybrid.simulate(model, args.t_final, **options)
        error = None
    except hybrid.SimulationError as exc:
        traj, error = exc.trajectory, exc
    print(f"model        {model.name}")
    print(f"termination  {traj.termination if error is None else 'error'}: {traj.message if error is None else error}")
    print(f"jumps        {len(traj.jumps)}")
    print(f"final time   {traj.t_final:.10g}")
    print(f"final mode   {traj.final_mode}")
    print(f"final state  {_format_state(traj.final_state)}")
    if traj.zeno_time is not None:
        print(f"zeno time    {traj.zeno_time:.10g}")
    if options["dense_output"]:
        print(f"dense output kept for {traj.flow_intervals} flow intervals")
    stats = traj.stats
    stepper = f"{options['method']} (compiled)" if args.backend == "compiled" else options["method"]
    print(f"solver       {stepper}: {stats['steps']} steps, {stats['nfev']} flow evaluations, "
          f"{stats['njev']} Jacobians ({stats.get('exact_jacobians', 0)} exact), {stats['nlu']} LU decompositions")
    if args.json:
        Path(args.json).write_text(json.dumps(traj.to_dict()) + "\n")
        print(f"wrote        {args.json}")
    if args.csv:
        traj.to_csv(args.csv)
        print(f"wrote        {args.csv} ({len(traj.t)} rows)")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        ax = traj.plot()
        ax.figure.savefig(args.plot, dpi=120, bbox_inches="tight")
        plt.close(ax.figure)
        print(f"wrote        {args.plot}")
    return 0 if error is None else 1


def cmd_sweep(args: argparse.Namespace) -> int:
    from hybrid.sweep import parse_grid, sweep, table_columns, write_table

    _check_outputs(args, ("table",))
    if args.out and not Path(args.out).resolve().parent.is_dir():
        raise hybrid.ModelError(f"--out {args.out}: the folder it goes in does not exist")
    model = _resolve(args.model)
    grid = parse_grid(args.param)
    rows = sweep(model, grid, args.t_final, out=args.out, workers=args.workers, progress=sys.stderr.isatty(),
                 force=args.force, **_simulate_options(args))
    table = Path(args.table) if args.table else (Path(args.out) / "table.csv" if args.out else None)
    if table is not None:
        write_table(rows, table, table_columns(model, grid))
    from collections import Counter

    ends = Counter(r["termination"] for r in rows)
    errors = [r for r in rows if r["status"] == 2]
    print(f"sweep        {model.name}: {len(rows)} runs over {', '.join(f'{k} ({len(v)} values)' for k, v in grid.items())}")
    print(f"terminations {', '.join(f'{name} {count}' for name, count in sorted(ends.items()))}")
    if errors:
        print(f"errors       {len(errors)} runs (first: run {errors[0]['run']}, {errors[0]['message']})")
    if table is not None:
        print(f"wrote        {table}")
    return 1 if errors else 0


def cmd_navigate(args: argparse.Namespace) -> int:
    from models.navigation import random_scenario, run
    from models.navigation.scenario import rules_params

    if args.obstacles < 0:
        raise hybrid.ModelError(f"--obstacles {args.obstacles}: the number of obstacles is 0 or more")
    if not (args.t_final > 0 and args.t_final < float("inf")):
        raise hybrid.ModelError(f"--t-final {args.t_final}: the run's duration must be a positive number of seconds")
    if args.plot and not Path(args.plot).resolve().parent.is_dir():
        raise hybrid.ModelError(f"--plot {args.plot}: the folder does not exist")
    scenario = random_scenario(args.obstacles, args.seed, params=rules_params(args.rules))
    result = run(scenario, adaptive=not args.no_adaptive, safety=not args.no_safety, t_final=args.t_final)
    options = (f"{args.obstacles} obstacles, seed {args.seed}, {args.rules} rules, adaptive function "
               f"{'off' if args.no_adaptive else 'on'}, safety mode {'off' if args.no_safety else 'on'}")
    print(f"navigation   {options}")
    rows = [("outcome", result.outcome), ("reached", result.reached),
            ("time to target [s]", f"{result.time_to_target:.3f}"), ("I_v", f"{result.I_v:.4f}"),
            ("I_w", f"{result.I_w:.4f}"), ("min clearance [m]", f"{result.min_clearance:.4f}"),
            ("switches", result.switches), ("path length [m]", f"{result.path_length:.3f}")]
    for name, value in rows:
        print(f"{name:20} {value}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from models.navigation.plots import draw_run

        fig, ax = plt.subplots(figsize=(9, 7), layout="constrained")
        flags = (f"{args.rules} rules, adaptive function {'off' if args.no_adaptive else 'on'}, "
                 f"safety mode {'off' if args.no_safety else 'on'}")
        draw_run(ax, scenario, result, title=f"seed {args.seed}, {args.obstacles} obstacles, {flags}\n"
                                             f"{result.outcome}, min clearance {result.min_clearance:.3f} m")
        fig.savefig(args.plot, dpi=110)
        plt.close(fig)
        print(f"wrote        {args.plot}")
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    from models.navigation.campaign import LABELS, campaign, write_study

    if args.workers is not None and args.scheduler is not None:
        raise hybrid.ModelError("give --workers or --scheduler, not both")
    rows = campaign(args.runs, args.obstacles, args.seed, args.workers, not args.no_safety, args.t_final,
                    out=args.out, scheduler=args.scheduler, moving=args.moving, compare=args.compare,
                    force=args.force, rules=args.rules, backend=args.backend)
    print(write_study(rows, args.out, {"runs": args.runs, "obstacles": args.obstacles, "seed": args.seed,
                                       "safety": not args.no_safety, "moving": args.moving, "compare": args.compare,
                                       "rules": args.rules},
                      LABELS[args.compare]))
    print(f"wrote {args.out}/runs.csv, table.csv, table.json, table.txt, histograms.png")
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from models import figures
    from models.navigation import figures as navigation_figures

    figures.make_all(Path(args.out))
    navigation_figures.make_all(Path(args.out))
    print(f"figures written to {args.out}")
    return 0


def cmd_graph(args: argparse.Namespace) -> int:
    model = _resolve(args.model)
    out = Path(args.out) if args.out else None
    if out is None:
        sys.stdout.write(hybrid.to_dot(model))
    elif out.suffix.lower() == ".dot":
        out.write_text(hybrid.to_dot(model))
        print(f"wrote {out}")
    elif out.suffix.lower() in (".png", ".svg", ".pdf"):
        hybrid.draw(model, str(out))
        print(f"wrote {out}")
    else:
        raise hybrid.ModelError(f"--out {out}: use a .dot, .png, .svg or .pdf file")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    import verification

    model = _resolve(args.model)
    if args.check_certificate:
        from hybrid.limits import json_loads

        try:
            certificate = json_loads(Path(args.check_certificate).read_text(encoding="utf-8"))
        except OSError as exc:
            raise hybrid.ModelError(f"--check-certificate {args.check_certificate}: {exc.strerror}") from None
        except (UnicodeDecodeError, ValueError) as exc:
            raise hybrid.ModelError(f"--check-certificate {args.check_certificate}: not a JSON certificate ({exc})") from None
        result = verification.check_certificate(model, certificate)
        print(result)
        return 0 if result.ok else 1
    for flag in ("certificate", "json"):
        target = getattr(args, flag)
        if target and not Path(target).resolve().parent.is_dir():
            raise hybrid.ModelError(f"--{flag} {target}: the folder does not exist")
    if args.certificate and not args.prove:
        raise hybrid.ModelError("--certificate needs --prove (only proofs make certificates)")
    reports = [verification.check_structure(model, samples=args.samples)]
    region = read.parse_region(args.region)
    if (args.lyapunov or args.invariant) and not region:
        raise hybrid.ModelError("--lyapunov and --invariant need at least one --region NAME=LOW:HIGH")
    strict = None if not args.non_strict else False
    prove_options = {"max_boxes": args.max_boxes, "time_limit": args.time_limit, "workers": args.workers,
                     "progress": sys.stderr.isatty()}
    if args.lyapunov:
        if args.prove:
            reports.append(verification.prove_lyapunov(model, args.lyapunov, region, modes=args.mode or None,
                                                       alpha=args.alpha, strict=strict is None, exclude=args.exclude,
                                                       where=args.where, **prove_options))
        else:
            reports.append(verification.check_lyapunov(model, args.lyapunov, region, modes=args.mode or None,
                                                       alpha=args.alpha, starts=args.starts, samples=args.samples,
                                                       strict=False if args.non_strict else None,
                                                       exclude=args.exclude or 1e-3))
    if args.invariant:
        if not args.prove:
            raise hybrid.ModelError("--invariant is a proof: add --prove")
        reports.append(verification.prove_invariant(model, args.mode or None, args.invariant, region, args.kind,
                                                    delta=args.delta, band=args.band, where=args.where,
                                                    **prove_options))
    for report in reports:
        print(report)
    if args.json:
        Path(args.json).write_text(json.dumps([r.to_dict() for r in reports], indent=2, default=float) + "\n")
        print(f"wrote {args.json}")
    if args.certificate:
        proofs = [r.certificate for r in reports if r.certificate is not None]
        combined = dict(proofs[0], conditions=[c for p in proofs for c in p["conditions"]])
        from hybrid.campaign import atomic_write

        atomic_write(Path(args.certificate), json.dumps(combined) + "\n")
        print(f"wrote {args.certificate} ({sum(len(c['leaves']) for c in combined['conditions'])} boxes; "
              f"check it with: hybrid verify {args.model} --check-certificate {args.certificate})")
    if args.prove:
        proofs = [f for r in reports[1:] for f in r.findings]
        if any(f.outcome == "falsified" for f in proofs):
            return 1
        return 0 if all(f.outcome == "proved" for f in proofs) and reports[0].ok else 3
    return 1 if any(not r.ok for r in reports) else 0


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Examples kept as written, and every option's default shown (unless its help says it)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        unset = action.default is None or action.default is False or action.default == [] \
            or action.default == argparse.SUPPRESS
        if "default" in text or unset or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def _solver_flags(sub: argparse.ArgumentParser) -> None:
    sub.add_argument("--method", default=None,
                     help="scipy stepper (LSODA, RK45, DOP853, Radau, BDF, RK23; default LSODA, RK45 with "
                          "--backend compiled)")
    sub.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance of the stepper")
    sub.add_argument("--atol", type=float, default=1e-10, help="absolute tolerance of the stepper")
    sub.add_argument("--max-step", type=float, default=None, help="largest step (default: no limit)")
    sub.add_argument("--max-jumps", type=int, default=10_000, help="stop after this many jumps")
    sub.add_argument("--jacobian", choices=["exact", "finite-difference"], default="exact",
                     help="the flow's Jacobian for implicit steppers: CasADi's exact one or scipy's approximation")
    sub.add_argument("--ties", choices=["error", "declaration"], default="error",
                     help="two transitions enabled together with equal priority: an error, or the first declared")
    sub.add_argument("--backend", choices=["vm", "c", "compiled"], default="vm",
                     help="vm: the per-step functions on CasADi's virtual machine; c: compiled to C by the "
                          "system's compiler (the same results; cached in $HYBRID_CACHE); compiled: the flows "
                          "stepped in C too (Dormand-Prince 5(4), scipy's RK45 rules; several times faster)")
    sub.add_argument("--policy", default="urgent", metavar="urgent|lazy|SEED",
                     help="when non-urgent transitions fire: as soon as enabled, only when the invariant forces "
                          "it, or at seeded random times")


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="hybrid", description="Hybrid automata: simulate, draw and verify.")
    top.add_argument("--verbose", action="store_true", help="show the traceback of an error")
    sub = top.add_subparsers(dest="command", required=True)

    nav = sub.add_parser("navigate", help="the main job: one navigation run on an embedded default scene",
                         description=NAVIGATE_FIELDS, epilog=EXAMPLES["navigate"],
                         formatter_class=Formatter)
    nav.add_argument("--obstacles", type=int, default=10, help="obstacles in the random environment (default 10)")
    nav.add_argument("--seed", type=int, default=1, help="the random environment (default 1)")
    nav.add_argument("--rules", choices=["safe", "paper"], default="safe",
                     help="safe: avoid the obstacle whose influence ellipse is nearest (default); paper: the one "
                          "whose centre is nearest, as the spec says (the reproduction)")
    nav.add_argument("--no-adaptive", action="store_true", help="without the adaptive function")
    nav.add_argument("--no-safety", action="store_true", help="without the safety mode")
    nav.add_argument("--t-final", type=float, default=200.0, help="longest run, in seconds (default 200)")
    nav.add_argument("--plot", metavar="PNG", help="write the path, coloured by mode")
    nav.set_defaults(run=cmd_navigate)

    camp = sub.add_parser("campaign", help="the statistical study (resumable, local pool or Dask)",
                          epilog=EXAMPLES["campaign"], formatter_class=Formatter)
    camp.add_argument("--runs", type=int, default=1000, help="environments (each run with and without the compared feature)")
    camp.add_argument("--obstacles", type=int, default=10, help="obstacles per environment")
    camp.add_argument("--seed", type=int, default=0, help="seed of the first environment")
    camp.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    camp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask distributed scheduler")
    camp.add_argument("--no-safety", action="store_true", help="without the safety mode")
    camp.add_argument("--moving", type=float, default=0.0, help="share of moving obstacles (0..1)")
    camp.add_argument("--compare", choices=["adaptive", "planned", "perceived"], default="adaptive",
                      help="adaptive: with/without AF (default); planned: planned vs reactive; perceived: "
                           "perceived vs known obstacles (both with AF)")
    camp.add_argument("--t-final", type=float, default=200.0, help="longest run, in seconds")
    camp.add_argument("--out", default="results/study",
                      help="output directory: resumable; refused if started with other parameters")
    camp.add_argument("--force", action="store_true",
                      help="start afresh in an output directory started with other parameters")
    camp.add_argument("--rules", choices=["safe", "paper"], default="safe",
                      help="safe: avoid the nearest influence ellipse (default); paper: the spec's nearest centre")
    camp.add_argument("--backend", choices=["vm", "compiled"], default="vm",
                      help="vm: scipy's LSODA on CasADi's virtual machine (default, the shipped studies); compiled: "
                           "Dormand-Prince 5(4) stepped in C (several times faster; a folder keeps one backend)")
    camp.set_defaults(run=cmd_campaign)

    figs = sub.add_parser("figures", help="regenerate every figure of the docs",
                          epilog=EXAMPLES["figures"], formatter_class=Formatter)
    figs.add_argument("--out", default="docs/figures", help="folder for the PNG files")
    figs.set_defaults(run=cmd_figures)

    sim = sub.add_parser("simulate", help="simulate a model file or a shipped model",
                         epilog=EXAMPLES["simulate"], formatter_class=Formatter)
    sim.add_argument("model", help="a .toml/.json model file, or the name of a shipped model")
    sim.add_argument("--t-final", type=float, default=10.0, help="end time")
    sim.add_argument("--x0", action="append", default=[], metavar="NAME=VALUE",
                     help="initial value of a state (repeatable; the others keep the model's)")
    sim.add_argument("--mode", default=None, help="initial mode (default: the model's)")
    sim.add_argument("--input", action="append", default=[], metavar="NAME=VALUE|T1:V1,T2:V2,...",
                     help="an input's signal: a constant or samples (repeatable; the others at the centre of "
                          "their range)")
    sim.add_argument("--hold", choices=["zero", "linear"], default=None,
                     help="how every --input's samples are held: piecewise constant (default) or joined by lines")
    sim.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                     help="override a parameter (repeatable)")
    _solver_flags(sim)
    sim.add_argument("--t-eval", metavar="START:STOP:N|T1,T2,...", default=None,
                     help="the flow samples to keep (default: every solver step); the start and the jumps are always kept")
    sim.add_argument("--dense", action="store_true", help="keep the solver's dense output (--plot implies it)")
    sim.add_argument("--plot", metavar="PNG", help="write a plot of the states, from the dense output")
    sim.add_argument("--json", metavar="FILE", help="write the trajectory (samples, outputs, jumps) as JSON")
    sim.add_argument("--csv", metavar="FILE", help="write the samples as CSV: t, j, mode, states, outputs, inputs")
    sim.set_defaults(run=cmd_simulate)

    swp = sub.add_parser("sweep", help="simulate a grid of parameter values on all cores, into one table",
                         description="One simulation per point of the grid (the product of the --param values), "
                                     "on all cores; the table has a row per point: run, status (0: ended at "
                                     "t-final or in a terminal mode, 1: ended early, e.g. Zeno or max-jumps, 2: a "
                                     "simulation error, see message), termination, message, jumps, t_final, "
                                     "zeno_time, final_mode, steps, the parameters, and the final state.",
                         epilog=EXAMPLES["sweep"], formatter_class=Formatter)
    swp.add_argument("model", help="a .toml/.json model file, or the name of a shipped model")
    swp.add_argument("--param", action="append", default=[], required=True,
                     metavar="NAME=LOW:HIGH:N|V1,V2,...",
                     help="a parameter's values: N evenly spaced from LOW to HIGH, or a list (repeat for a grid)")
    swp.add_argument("--t-final", type=float, default=10.0, help="end time")
    _solver_flags(swp)
    swp.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    swp.add_argument("--out", default=None, help="campaign folder: one file per run, resumable")
    swp.add_argument("--force", action="store_true", help="start afresh in a folder started with other parameters")
    swp.add_argument("--table", metavar="CSV", default=None, help="the table (default: OUT/table.csv)")
    swp.set_defaults(run=cmd_sweep)

    ver = sub.add_parser("verify", help="structural checks, and a Lyapunov check with --lyapunov",
                         epilog=EXAMPLES["verify"], formatter_class=Formatter)
    ver.add_argument("model", help="a .toml/.json model file, or the name of a shipped model")
    ver.add_argument("--lyapunov", metavar="EXPR", help="a Lyapunov candidate V (text expression)")
    ver.add_argument("--region", action="append", default=[], metavar="NAME=LOW:HIGH",
                     help="the box of states searched (repeat for each state)")
    ver.add_argument("--mode", action="append", default=[], help="check only these modes (repeatable)")
    ver.add_argument("--alpha", type=float, default=0.0, help="require V' <= -alpha V (default: 0, i.e. V' < 0)")
    ver.add_argument("--non-strict", action="store_true", help="require V' <= 0 (with --alpha: <= -alpha V) "
                     "instead of < 0, e.g. energy conservation")
    ver.add_argument("--exclude", type=float, default=0.0,
                     help="leave out the ball of this radius around the origin of the region's states (default 0; "
                          "the sampled check uses 1e-3 when 0)")
    ver.add_argument("--where", metavar="CONDITION", help="restrict the region to where this condition holds")
    ver.add_argument("--prove", action="store_true",
                     help="prove by interval branch and bound instead of searching for counterexamples; "
                          "exit 0 proved, 1 falsified, 3 undecided (2 is a usage or model error)")
    ver.add_argument("--invariant", metavar="H", help="prove that {H <= 0} is invariant (with --prove; see --kind)")
    ver.add_argument("--kind", choices=["sublevel", "level", "attractive"], default="sublevel",
                     help="for --invariant: {H <= 0} (sublevel), H = 0 in the delta-sense (level), or attractivity "
                          "of H = 0 on delta <= |H| <= band (default: sublevel)")
    ver.add_argument("--delta", type=float, default=0.0, help="for --invariant: the band delta (default 0)")
    ver.add_argument("--band", type=float, default=None, help="for --kind attractive: the outer band (required)")
    ver.add_argument("--certificate", metavar="FILE", help="with --prove: write the proof certificate (JSON)")
    ver.add_argument("--check-certificate", metavar="FILE", help="re-check a certificate against the model")
    ver.add_argument("--max-boxes", type=int, default=100_000, help="proof budget in boxes (default 100000)")
    ver.add_argument("--time-limit", type=float, default=60.0, help="proof budget in seconds (default 60)")
    ver.add_argument("--workers", type=int, default=1, help="processes for a proof (default 1)")
    ver.add_argument("--starts", type=int, default=20, help="optimisation starts per condition")
    ver.add_argument("--samples", type=int, default=500, help="Hypothesis samples per condition")
    ver.add_argument("--json", metavar="FILE", help="write the reports as JSON")
    ver.set_defaults(run=cmd_verify)

    graph = sub.add_parser("graph", help="the mode graph as Graphviz DOT or an image",
                           epilog=EXAMPLES["graph"], formatter_class=Formatter)
    graph.add_argument("model", help="a .toml/.json model file, or the name of a shipped model")
    graph.add_argument("--out", help="output .dot, .png, .svg or .pdf (default: DOT on stdout)")
    graph.set_defaults(run=cmd_graph)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("hybrid: interrupted", file=sys.stderr)
        return 130
    except (hybrid.ModelError, hybrid.SimulationError, OSError, KeyError) as exc:
        if args.verbose:
            raise
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        if isinstance(exc, OSError) and exc.filename and exc.strerror:
            message = f"{exc.filename}: {exc.strerror}"
        print(f"hybrid: error: {message}", file=sys.stderr)
        # Ctrl-C in a campaign: the finished runs are kept, and the shell sees an interrupt.
        campaign = sys.modules.get("hybrid.campaign")  # imported only by the commands that run campaigns
        return 130 if campaign is not None and isinstance(exc, campaign.CampaignInterrupted) else 2


if __name__ == "__main__":
    sys.exit(main())
