"""``sb3-teampref experiment {run,status,report,evaluate} SPEC``: the paper's study from a grid spec.

::

    sb3-teampref experiment run figure4_cheetah_cpu --workers 2        # this machine
    sb3-teampref experiment run tiny.yml --workers 0                   # in this process (debugging)
    sb3-teampref experiment run figure4 --backend ray --address auto --out /shared/figure4
    sb3-teampref experiment run figure4 --only env=MAHalfCheetah-v0 --only method=pebble,rune
    sb3-teampref experiment status figure4_cheetah_cpu
    sb3-teampref experiment report figure4_cheetah_cpu               # results.csv, figures, claims.md
    sb3-teampref experiment evaluate figure4_cheetah_cpu --episodes 20 --seed 0   # kept policies again, no training

``SPEC`` is a path or the name of a shipped spec (``zoo_configs/experiments/``). ``--out``
defaults to ``runs/experiments/<spec name>``. Running the same command again skips finished
cells and resumes unfinished ones from their checkpoints. ``evaluate`` runs each finished cell's
``policy.zip`` over ``--episodes`` episodes from reset seed ``--seed`` in the cell's evaluation
env, writes ``reevaluations.json`` per cell and ``reevaluation_<N>ep_seed<S>.csv`` in ``--out``,
and names the cells it skips (no policy).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec

__all__ = ["main"]


def _count(text: str, minimum: int) -> int:
    """An integer argument of at least ``minimum``, refused with its value before any work."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < minimum:
        raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-teampref experiment", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, text in (
        ("run", "run the cells not finished yet"),
        ("status", "cells done, running, to do and failed"),
        ("report", "results.csv, figures and claims.md"),
        ("evaluate", "re-evaluate the finished cells' policy.zip, without training"),
    ):
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("spec", help="a spec file or a shipped spec's name (figure4, figure5, ...)")
        p.add_argument("--out", default=None, help="output folder (default: runs/experiments/<spec name>)")
        p.add_argument(
            "--only",
            nargs="+",
            action="extend",
            default=[],
            metavar="KEY=VALUE",
            help="only cells with env, condition, method or seed; repeated, every filter holds",
        )
        if name == "run":
            p.add_argument(
                "--workers",
                type=lambda text: _count(text, 0),
                default=2,
                help="local backend: cells at a time, one core and one fresh process each; 0: one after another in "
                "this process (no start-up per cell: short grids, debugging)",
            )
            p.add_argument("--backend", choices=["local", "ray"], default="local")
            p.add_argument("--address", default=None, help="Ray cluster address, e.g. auto (default: a local Ray)")
            p.add_argument("-v", "--verbose", type=int, default=0, help="1: print evaluations and feedback sessions")
            p.add_argument("--no-progress-bar", action="store_true")
        if name == "report":
            p.add_argument("--report-dir", default=None, help="where to write the report (default: the output folder)")
        if name == "evaluate":
            p.add_argument("--episodes", type=lambda text: _count(text, 1), required=True, help="evaluation episodes per cell")
            p.add_argument(
                "--seed",
                type=lambda text: _count(text, 0),
                required=True,
                help="reset seed of each cell's first episode (the env is reseeded once)",
            )
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``sb3-teampref experiment``."""
    args = _parser().parse_args(argv)
    try:
        spec = load_spec(args.spec)
        out = Path(args.out) if args.out else Path("runs") / "experiments" / spec.name
        from sb3_teampref.experiments.runner import describe_status, experiment_status, filter_cells, run_experiment

        cells = filter_cells(spec.cells(), args.only)
        if args.command == "run":
            outcomes = run_experiment(
                spec,
                out,
                workers=args.workers,
                backend=args.backend,
                address=args.address,
                only=args.only,
                verbose=args.verbose,
                progress_bar=not args.no_progress_bar,
            )
            failed = [key for key, outcome in outcomes.items() if outcome == "failed"]
            print(describe_status(experiment_status(spec, out, cells)))
            if failed:
                raise SystemExit(f"{len(failed)} cell(s) failed; their tracebacks are in {out}/<cell>/error.txt")
        elif args.command == "status":
            statuses = experiment_status(spec, out, cells)
            print(describe_status(statuses))
            from sb3_teampref.experiments.cost import remaining_core_hours

            left = sum(st.state != "done" for st in statuses)
            print(f"predicted remaining: {remaining_core_hours(spec, statuses):.2f} core-hours ({left} cells not done)")
        elif args.command == "evaluate":
            from sb3_teampref.experiments.evaluate import ReevaluationError, reevaluate_experiment

            try:
                reevaluate_experiment(spec, out, args.episodes, args.seed, cells)
            except ReevaluationError as error:
                raise SystemExit(f"sb3-teampref experiment evaluate: {error}") from None
        else:
            from sb3_teampref.experiments.report import write_report

            written = write_report(spec, out, Path(args.report_dir) if args.report_dir else None)
            for path in written:
                print(path)
    except ExperimentSpecError as error:
        raise SystemExit(f"sb3-teampref experiment: {error}") from None
