"""The report's figures: the paper's Figures 4 and 5, the references, and the aggregate.

Each takes a results table (:func:`~sb3_teampref.experiments.results.collect_results`) and
writes a PNG and a PDF (:func:`_save`); each draws the evaluations of unfinished cells so far too,
except the aggregate, which reads finished cells only.

* :func:`plot_figure4`: a row per env; columns (a) flexible vs specified, (b) no access,
  (c) partial access (each against specified, dotted); a line per method, mean +/- std over
  seeds; SB3 SAC on the true reward in grey where the grid has it; dash-dotted, where the cells
  recorded it, the team as it trains (``training_return_mean``: the training episodes, with the
  human who acted);
* :func:`plot_figure5`: a panel per env, the methods under Specified Orchestration (where it has
  more than one curve);
* :func:`plot_references`: a panel per env, SB3's SAC and FastSAC (where the grid has both);
* :func:`plot_aggregate`: the normalised score of each method and condition (each cell's mean
  over its last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations): the
  mean and its 95% t-interval, or rliable's IQM with a stratified-bootstrap CI where a group
  pools at least :data:`~sb3_teampref.experiments.statistics.POOLED_IQM_MIN_RUNS` runs over two
  or more envs.

Each curve is drawn by :func:`~sb3_teampref.zoo.plots.plot_curves`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_teampref.experiments.results import _REFERENCE, LATE_EVALUATIONS, _scores_by_group, normalised_readings
from sb3_teampref.experiments.spec import ExperimentSpec
from sb3_teampref.experiments.statistics import POOLED_IQM_MIN_RUNS, _iqm_ci, _matrix, _pools_enough, mean_interval
from sb3_teampref.zoo.plots import plot_curves

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURE4_COLUMNS", "plot_aggregate", "plot_figure4", "plot_figure5", "plot_references"]

#: Figure 4's columns: the condition each one sets against Specified Orchestration; the last,
#: beyond the paper, also draws ``partial_access`` (random actions after the budget), dashed.
FIGURE4_COLUMNS = (
    ("flexible", "(a) Human Flexibility"),
    ("no_access", "(b) no access"),
    ("partial_access", "(c) partial access"),
    ("partial_access_bc", "(d) partial access, cloned human after"),
)
_METHOD_COLORS = {"pebble": "tab:blue", "rune": "tab:red", "surf": "tab:green"}


def _save(fig: Figure, path: Path) -> list[Path]:
    """Write ``fig`` as PNG and PDF, then close it (pyplot keeps every open figure alive)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    written = []
    for suffix in (".png", ".pdf"):
        fig.savefig(path.with_suffix(suffix), dpi=120, bbox_inches="tight")  # no label cut off
        written.append(path.with_suffix(suffix))
    plt.close(fig)
    return written


def _band_lines(ax: Axes, band: dict[str, Any]) -> None:
    """The band's expert (dashed, where it has one) and random AI (dotted) returns."""
    if "expert_ai" in band:
        ax.axhline(band["expert_ai"]["mean"], color="gray", ls="--", lw=0.8)
    ax.axhline(band["random_ai"]["mean"], color="gray", ls=":", lw=0.8)


def plot_figure4(spec: ExperimentSpec, df: pd.DataFrame, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 4's layout: a row per env, a column per condition against specified (:data:`FIGURE4_COLUMNS`).

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param path: the figure's path without its suffix (``.png`` and ``.pdf`` are written).
    :return: the files written (none where the grid has nothing to draw).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [(c, title) for c, title in FIGURE4_COLUMNS if c in spec.conditions]
    if not columns or "specified" not in spec.conditions:
        return []
    fig, axes = plt.subplots(len(spec.envs), len(columns), figsize=(4.5 * len(columns), 3.4 * len(spec.envs)), squeeze=False)
    for row, env_id in enumerate(spec.envs):
        for col, (condition, title) in enumerate(columns):
            ax = axes[row][col]
            for method in spec.methods:
                color = _METHOD_COLORS.get(method)
                plot_curves(ax, df, env_id, condition, method, color=color, label=f"{method}, {condition}")
                plot_curves(ax, df, env_id, "specified", method, color=color, ls=":", label=f"{method}, specified")
                if condition == "partial_access_bc":
                    plot_curves(ax, df, env_id, "partial_access", method, color=color, ls="--", label=f"{method}, random after")
                if condition != "specified":
                    as_trains = dict(color=color, ls="-.", lw=0.8, label=f"{method}, {condition}, as it trains")
                    plot_curves(ax, df, env_id, condition, method, column="training_return_mean", **as_trains)
            if _REFERENCE in spec.references:
                plot_curves(ax, df, env_id, "specified", _REFERENCE, color="gray", lw=1, label="SAC, true reward")
            _band_lines(ax, bands.get(env_id, {"random_ai": {"mean": np.nan}}))
            ax.set_title(f"{env_id}: {title}", fontsize=9)
            ax.set_xlabel("env steps")
            if col == 0:
                ax.set_ylabel("true team return (real human; -. as it trains)")
            ax.legend(fontsize=6)
    return _save(fig, path)


def _specified_panels(
    spec: ExperimentSpec,
    df: pd.DataFrame,
    bands: dict[str, dict[str, Any]],
    path: Path,
    curves: list[tuple[str, dict[str, Any]]],
    title: str,
) -> list[Path]:
    """A panel per env under Specified Orchestration: one curve per ``(method, style)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(spec.envs), figsize=(4.2 * len(spec.envs), 3.4), squeeze=False)
    for ax, env_id in zip(axes[0], spec.envs, strict=True):
        for method, style in curves:
            plot_curves(ax, df, env_id, "specified", method, **style)
        _band_lines(ax, bands.get(env_id, {"random_ai": {"mean": np.nan}}))
        ax.set_title(f"{env_id}: {title}", fontsize=9)
        ax.set_xlabel("env steps")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("true team return (real human)")
    return _save(fig, path)


def plot_figure5(spec: ExperimentSpec, df: pd.DataFrame, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 5's layout: a panel per env, the methods under Specified Orchestration.

    Not drawn for a grid with one curve there (one method, no reference): Figure 4 holds it.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param path: the figure's path without its suffix (``.png`` and ``.pdf`` are written).
    :return: the files written (none where the grid has nothing to draw).
    """
    curves = [(m, {"color": _METHOD_COLORS.get(m), "label": m}) for m in spec.methods]
    if _REFERENCE in spec.references:
        curves.append((_REFERENCE, {"color": "gray", "lw": 1, "label": "SAC, true reward"}))
    if "specified" not in spec.conditions or len(curves) < 2:
        return []
    return _specified_panels(spec, df, bands, path, curves, "Specified Orchestration")


def plot_references(spec: ExperimentSpec, df: pd.DataFrame, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """A panel per env: the reference learners' curves (SB3 SAC and FastSAC), when the grid has both.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param path: the figure's path without its suffix (``.png`` and ``.pdf`` are written).
    :return: the files written (none where the grid has nothing to draw).
    """
    if not {"sac", "fastsac"} <= set(spec.references):
        return []
    curves = [
        ("sac", {"color": "gray", "label": "SB3 SAC"}),
        ("fastsac", {"color": "tab:purple", "ls": "--", "label": "FastSAC"}),
    ]
    return _specified_panels(spec, df, bands, path, curves, "true team reward")


def plot_aggregate(spec: ExperimentSpec, df: pd.DataFrame, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """The normalised score per method and condition, on the verdicts' reading (each cell's mean
    over its last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations), with the real human.

    A group pooling at least :data:`~sb3_teampref.experiments.statistics.POOLED_IQM_MIN_RUNS` runs over two or more envs gets
    rliable's IQM with a 95% stratified-bootstrap CI; any other gets its mean with a 95%
    t-interval over its runs. Each label says which.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param path: the figure's path without its suffix (``.png`` and ``.pdf`` are written).
    :return: the files written (none where the grid has nothing to draw).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores = _scores_by_group(normalised_readings(df, bands), "late")
    matrices = {f"{m}, {c}": mat for (m, c), per_env in sorted(scores.items()) if (mat := _matrix(per_env)) is not None}
    if not matrices:
        return []
    pooled = _iqm_ci({k: m for k, m in matrices.items() if _pools_enough(m)})
    est, names = {}, []
    for name, matrix in matrices.items():
        if name in pooled:
            est[name] = pooled[name]
            names.append(f"{name} (IQM, {matrix.size} runs)")
        else:
            runs = matrix.ravel()
            low, high = mean_interval(runs) if len(runs) > 1 else (np.nan, np.nan)
            est[name] = (float(runs.mean()), float(low), float(high))
            names.append(f"{name} (mean, n={len(runs)})")
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(names) + 1.6))
    for i, (point, lo, hi) in enumerate(est.values()):
        ax.plot([lo, hi], [i, i], color="tab:blue", lw=6, alpha=0.5, solid_capstyle="butt")
        ax.plot([point], [i], "k|", ms=14)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.axvline(1.0, color="gray", ls="--", lw=0.8)
    ax.axvline(0.0, color="gray", ls=":", lw=0.8)
    ax.set_xlabel(
        f"normalised score, mean of each cell's last {LATE_EVALUATIONS} evaluations (0 random AI, 1 expert's AI half)\n"
        f"mean and 95% t-interval; IQM and 95% stratified bootstrap where >= {POOLED_IQM_MIN_RUNS} runs pool over envs",
        fontsize=8,
    )
    ax.set_title(f"{spec.name}: {', '.join(spec.envs)}", fontsize=9)
    return _save(fig, path)
