"""The report of a grid: one tidy table, the paper's figures, an aggregate, and claims.

:func:`write_report` reads every cell's ``evaluations.json`` under the output folder and writes
(:func:`render_report`)

* ``results.csv``: one row per cell and evaluation (:data:`RESULT_COLUMNS`, and ``finished``);
* ``figure4.png/.pdf``, ``figure5.png/.pdf``, ``references.png/.pdf`` and ``aggregate.png/.pdf``:
  the paper's figures, the reference learners and the normalised score of each method and
  condition (:mod:`~sb3_teampref.experiments.figures`);
* ``claims.md``: per claim of the paper (or of the spec's ``claims`` file), its rule, two verdicts (with the real human, the
  evaluation; as the team trained, the paper's curves), each on one pre-registered reading (each
  cell's mean over its last :data:`LATE_EVALUATIONS` evaluations) with the final evaluation and
  the area under the curve beside it (:mod:`~sb3_teampref.experiments.markdown`); and the
  comparisons beyond the paper (:mod:`~sb3_teampref.experiments.comparisons`): where the grid has
  ``partial_access_bc`` with ``partial_access`` and ``specified``, the share of the gap that the
  behaviour-cloned human closes (:func:`bc_gap_closed`), also as ``human_model_gap.json``; where
  the grid has both references, ``sac`` and ``fastsac``, whether FastSAC learns as SB3's SAC does
  (:func:`reference_agreement`); where the grid has more than one method under Specified
  Orchestration, each method's final returns per seed, its means, its cost, and its difference to
  the grid's first method (:func:`method_comparison`, also as ``methods.json``).

The report's parts are one module each:

* :mod:`~sb3_teampref.experiments.results`: the results table (:func:`collect_results`,
  :func:`load_results`), each cell's readings, the normalised score and its sanity bands;
* :mod:`~sb3_teampref.experiments.statistics`: the effects over seeds (:func:`compare_runs`),
  their t-intervals and exact permutation p-values, and the verdict rule (:func:`decide`);
* :mod:`~sb3_teampref.experiments.claims`: the paper's claims, read from data
  (``claims.yml``, :func:`~sb3_teampref.experiments.claim_set.load_claims`), and measured
  (:func:`evaluate_claims`);
* :mod:`~sb3_teampref.experiments.comparisons`, :mod:`~sb3_teampref.experiments.markdown` and
  :mod:`~sb3_teampref.experiments.figures`: the comparisons beyond the paper, ``claims.md`` and
  the figures.

This module writes them; it also names every one of their public functions and constants, as
before the split (``from sb3_teampref.experiments.report import claims_markdown`` still works).
Only finished cells enter the aggregate and the claims; the figures also draw the evaluations of
unfinished cells so far.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_teampref.experiments.cell import CELL_FILES
from sb3_teampref.experiments.claims import NEAR_OPTIMAL, Claim, ClaimRow, evaluate_claims
from sb3_teampref.experiments.comparisons import BC_GAP_TARGET, bc_gap_closed, method_comparison, reference_agreement
from sb3_teampref.experiments.figures import FIGURE4_COLUMNS, plot_aggregate, plot_figure4, plot_figure5, plot_references
from sb3_teampref.experiments.markdown import claims_markdown
from sb3_teampref.experiments.results import (
    LATE_EVALUATIONS,
    PROTOCOLS,
    READINGS,
    RESULT_COLUMNS,
    SANITY_BANDS,
    cell_readings,
    collect_results,
    final_scores,
    load_results,
    normalised_readings,
    runs_are_paired,
    sanity_bands,
    shipped_sanity_bands,
)
from sb3_teampref.experiments.spec import ExperimentSpec
from sb3_teampref.experiments.statistics import (
    ALPHA,
    CONFIDENCE,
    POOLED_IQM_MIN_RUNS,
    Effect,
    compare_runs,
    decide,
    mean_interval,
    paired_interval,
    permutation_p,
    welch_interval,
)
from sb3_teampref.zoo.plots import plot_curves

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "ALPHA",
    "BC_GAP_TARGET",
    "CONFIDENCE",
    "FIGURE4_COLUMNS",
    "LATE_EVALUATIONS",
    "NEAR_OPTIMAL",
    "POOLED_IQM_MIN_RUNS",
    "PROTOCOLS",
    "READINGS",
    "RESULT_COLUMNS",
    "SANITY_BANDS",
    "Claim",
    "ClaimRow",
    "Effect",
    "bc_gap_closed",
    "cell_readings",
    "claims_markdown",
    "collect_results",
    "compare_runs",
    "decide",
    "evaluate_claims",
    "final_scores",
    "load_results",
    "mean_interval",
    "method_comparison",
    "normalised_readings",
    "paired_interval",
    "permutation_p",
    "plot_aggregate",
    "plot_curves",
    "plot_figure4",
    "plot_figure5",
    "plot_references",
    "reference_agreement",
    "render_report",
    "runs_are_paired",
    "sanity_bands",
    "shipped_sanity_bands",
    "welch_interval",
    "write_report",
]


def _strict_json(obj: Any) -> str:
    """``obj`` as strict JSON, which every parser reads: a number that is not defined (the NaN
    bounds of a CI from one seed) is ``null``, not Python's ``NaN``."""

    def defined(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: defined(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [defined(v) for v in x]
        if isinstance(x, (float, np.floating)) and not np.isfinite(x):
            return None
        return x

    return json.dumps(defined(obj), indent=1, allow_nan=False) + "\n"


def render_report(spec: ExperimentSpec, df: pd.DataFrame, bands: dict[str, dict[str, Any]], report_dir: str | Path) -> list[Path]:
    """Write ``results.csv``, the figures and ``claims.md`` from a results table; return the paths.

    ``claims.md`` measures the spec's claims: its ``claims`` file, or the paper's where it names none.

    :param spec: the grid.
    :param df: its results (:func:`collect_results`, or :func:`load_results` of a shipped table).
    :param bands: the team sanity band per env (:func:`sanity_bands`).
    :param report_dir: where to write.
    """
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    csv = report_dir / "results.csv"
    df.to_csv(csv, index=False)
    written = [csv]
    written += plot_figure4(spec, df, bands, report_dir / "figure4")
    written += plot_figure5(spec, df, bands, report_dir / "figure5")
    written += plot_aggregate(spec, df, bands, report_dir / "aggregate")
    written += plot_references(spec, df, bands, report_dir / "references")
    claims = report_dir / "claims.md"
    claims.write_text(claims_markdown(spec, df, bands, spec.claims))
    written.append(claims)
    methods = method_comparison(spec, df)
    if methods:
        (report_dir / "methods.json").write_text(_strict_json(methods))
        written.append(report_dir / "methods.json")
    gap = bc_gap_closed(spec, df)
    if gap:
        (report_dir / "human_model_gap.json").write_text(_strict_json(gap))
        written.append(report_dir / "human_model_gap.json")
    return written


def write_report(
    spec: ExperimentSpec,
    out: str | Path,
    report_dir: str | Path | None = None,
    bands: dict[str, dict[str, Any]] | None = None,
) -> list[Path]:
    """The whole report of a grid's output folder; return the paths written.

    :param spec: the grid.
    :param out: its output folder (the cells' folders).
    :param bands: the team sanity band per env; default :func:`sanity_bands` (the package's band
        of each env that has one, every report's; another env's computed once and cached in
        ``report_dir/sanity_band.json``, which lists the bands the report used).
    :param report_dir: where to write (default: ``out``); it also caches the sanity bands. When
        it is another folder, each cell's ``config.json``, ``evaluations.json``, ``result.json``,
        final ``policy.zip`` and ``reevaluations.json`` (where it has them) are copied to
        ``report_dir/cells/<cell>/``: the provenance of every number, and a policy to re-evaluate.
        The copies are taken first and every number is read from them, so a cell that is still
        training cannot write an evaluation that the copy has and the report lacks.
    """
    out = Path(out)
    report_dir = Path(report_dir) if report_dir is not None else out
    report_dir.mkdir(parents=True, exist_ok=True)
    if bands is None:
        bands = sanity_bands(spec, report_dir / "sanity_band.json", package=SANITY_BANDS)
    if report_dir.resolve() == out.resolve():
        return render_report(spec, collect_results(spec, out), bands, report_dir)
    with tempfile.TemporaryDirectory(dir=report_dir) as snapshot:
        for cell in spec.cells():
            # result.json is written last: then these are final (a cell's policy exists once it finished)
            for name in ("result", "config", "evaluations", "policy", "reevaluations"):
                source = out / cell.key / CELL_FILES[name]
                if source.exists():
                    (Path(snapshot) / cell.key).mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, Path(snapshot) / cell.key / CELL_FILES[name])
        df = collect_results(spec, snapshot)
        written = render_report(spec, df, bands, report_dir)
        shutil.copytree(snapshot, report_dir / "cells", dirs_exist_ok=True)
    return written
