"""The report's comparisons beyond the paper's claims: the cloned human's gap, the methods, the references.

* :func:`bc_gap_closed`: where the grid has ``partial_access_bc`` with ``partial_access`` and
  ``specified``, the share of the gap that the behaviour-cloned human closes after the access
  budget (issue 15's target, :data:`BC_GAP_TARGET`), with Fieller's CI;
* :func:`method_comparison`: where the grid has more than one method under Specified
  Orchestration, each method's final returns per seed, its means, its cost, and its difference to
  the grid's first method (issue 20's table);
* :func:`reference_agreement`: where the grid has both references, ``sac`` and ``fastsac``,
  whether FastSAC learns as SB3's SAC does.

Each reads the finished cells of a results table
(:func:`~sb3_teampref.experiments.results.collect_results`) on every reading
(:data:`~sb3_teampref.experiments.results.READINGS`), the verdicts on each cell's mean over its
last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations, by
:func:`~sb3_teampref.experiments.statistics.decide`. The report writes them in ``claims.md``,
``human_model_gap.json`` and ``methods.json``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_teampref.experiments.results import LATE_EVALUATIONS, PROTOCOLS, READINGS, _final, cell_readings, runs_are_paired
from sb3_teampref.experiments.spec import ExperimentSpec
from sb3_teampref.experiments.statistics import Effect, _share_interval, compare_runs, decide

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["BC_GAP_TARGET", "bc_gap_closed", "method_comparison", "reference_agreement"]

#: The share of the gap between random actions after the budget and full access that the
#: behaviour-cloned human should close (issue 15's target).
BC_GAP_TARGET = 0.5
#: The gap's conditions: the cloned human after the budget, random actions after it, full access.
_GAP_CONDITIONS = ("partial_access_bc", "partial_access", "specified")


# ---------------------------------------------------------------------- the cloned human's gap
def _gap_reading(values: Mapping[str, np.ndarray], paired: Mapping[frozenset, bool]) -> dict[str, Any]:
    """One reading of the gap: each condition's returns, the two differences, the share."""
    share, low, high = _share_interval(values, paired, _GAP_CONDITIONS)
    differences = {}
    for name, (a, b) in {
        "bc_minus_random": ("partial_access_bc", "partial_access"),
        "full_minus_random": ("specified", "partial_access"),
    }.items():
        effect = compare_runs(values[a], values[b], paired=paired.get(frozenset((a, b)), False))
        differences[name] = effect
    if np.isnan(low):
        verdict = "inconclusive (one seed: no CI)"
    elif decide(differences["full_minus_random"])[0] != "holds":
        verdict = "inconclusive (no gap: full access is within seed noise of random actions)"
    else:
        verdict = "met" if low >= BC_GAP_TARGET else "not met" if high < BC_GAP_TARGET else "inconclusive"
    return {
        "returns": {c: {"mean": float(np.mean(v)), "std": float(np.std(v)), "n": len(v)} for c, v in values.items()},
        "gap_closed": share,
        "gap_closed_ci95": [low, high],
        "differences": differences,
        "verdict": verdict,
    }


def bc_gap_closed(spec: ExperimentSpec, df: pd.DataFrame) -> list[dict[str, Any]]:
    """The share of the gap that a behaviour-cloned human closes after the access budget.

    Per env and method with finished ``partial_access_bc``, ``partial_access`` and ``specified``
    cells: ``(bc - random) / (full - random)`` of the mean returns, where *random* is
    ``partial_access`` (random human actions after the budget, the paper) and *full* is
    ``specified``; 0 means BC is no better than random actions, 1 that it matches full access.
    Its 95% CI is Fieller's (:func:`~sb3_teampref.experiments.statistics._share_interval`):
    Welch-like for independent runs, with the covariance of runs paired by common random numbers
    (:func:`~sb3_teampref.experiments.results.runs_are_paired`).

    The verdict reads each cell's mean over its last
    :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations with the real human
    (``verdict``; ``training_verdict``: the same on the training episodes, with the human who
    acted): *met* when the CI lies at or above :data:`BC_GAP_TARGET`, *not met* when below,
    *inconclusive* when it straddles it. A share is a ratio, and means nothing where its
    denominator does not stand apart from 0: where full - random does not hold above 0 by
    :func:`~sb3_teampref.experiments.statistics.decide`, the verdict is *inconclusive (no gap)*,
    whatever the share's CI says.

    ``readings[protocol][reading]`` has every protocol and reading
    (:data:`~sb3_teampref.experiments.results.READINGS`); the flat keys are the older layout:
    ``gap_closed`` (final evaluation), ``late_gap_closed`` (the verdict's),
    ``training_gap_closed`` (the final training window, ``None`` where a cell did not record it),
    each with ``_ci95``, and ``return_differences`` (``[point, low, high]``).

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    """
    rows: list[dict[str, Any]] = []
    if not set(_GAP_CONDITIONS) <= set(spec.conditions) or df.empty or not df.finished.astype(bool).any():
        return rows
    readings = {protocol: cell_readings(df, column) for protocol, (column, _) in PROTOCOLS.items()}
    for env_id in spec.envs:
        for method in spec.methods:
            frames = {
                protocol: {c: r[(r.env_id == env_id) & (r.method == method) & (r.condition == c)] for c in _GAP_CONDITIONS}
                for protocol, r in readings.items()
            }
            if any(g.empty for g in frames["evaluation"].values()):
                continue
            paired = {
                frozenset((a, b)): runs_are_paired(spec, df, env_id, method, a, b)
                for i, a in enumerate(_GAP_CONDITIONS)
                for b in _GAP_CONDITIONS[i + 1 :]
            }
            entries: dict[str, dict[str, Any] | None] = {}
            for protocol, groups in frames.items():
                values = {r: {c: g.sort_values("seed")[r].to_numpy(dtype=float) for c, g in groups.items()} for r in READINGS}
                entries[protocol] = {
                    r: None if any(np.isnan(x).any() for x in v.values()) else _gap_reading(v, paired) for r, v in values.items()
                }
            evaluation, training = entries["evaluation"], entries["training"]
            late_training = training["late"]

            def legacy(entry):
                if entry is None:
                    return None
                return {k: [e.effect, e.low, e.high] for k, e in entry["differences"].items()}

            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "seeds": {c: g.seed.sort_values().tolist() for c, g in frames["evaluation"].items()},
                    "paired": {"-".join(sorted(k)): v for k, v in paired.items()},
                    "verdict_reading": READINGS["late"],
                    "verdict": evaluation["late"]["verdict"],
                    "training_verdict": "not recorded" if late_training is None else late_training["verdict"],
                    "target": BC_GAP_TARGET,
                    "readings": {
                        protocol: {
                            r: None if e is None else {**e, "differences": {k: d.to_dict() for k, d in e["differences"].items()}}
                            for r, e in entry.items()
                        }
                        for protocol, entry in entries.items()
                    },
                    "final_return": evaluation["final"]["returns"],
                    "gap_closed": evaluation["final"]["gap_closed"],
                    "gap_closed_ci95": evaluation["final"]["gap_closed_ci95"],
                    "training_final_return": None if training["final"] is None else training["final"]["returns"],
                    "training_gap_closed": None if training["final"] is None else training["final"]["gap_closed"],
                    "training_gap_closed_ci95": None if training["final"] is None else training["final"]["gap_closed_ci95"],
                    "late_evaluations": LATE_EVALUATIONS,
                    "late_final_return": evaluation["late"]["returns"],
                    "late_gap_closed": evaluation["late"]["gap_closed"],
                    "late_gap_closed_ci95": evaluation["late"]["gap_closed_ci95"],
                    "return_differences": {
                        "evaluation": legacy(evaluation["final"]),
                        "as_it_trains": legacy(training["final"]),
                        "last_evaluations": legacy(evaluation["late"]),
                    },
                }
            )
    return rows


# ---------------------------------------------------------------------- methods and references
def _reading_effects(a: pd.DataFrame, b: pd.DataFrame) -> dict[str, Effect]:
    """``a - b`` of two groups' readings (one row a seed; independent runs) per reading."""
    return {r: compare_runs(a[r].to_numpy(dtype=float), b[r].to_numpy(dtype=float)) for r in READINGS}


def _difference_entry(effects: dict[str, Effect], name: str) -> dict[str, Any]:
    """The verdict's difference (the late reading) and every reading beside it."""
    late = effects["late"]
    verdict, ci_only = decide(late, f"{name} higher", f"{name} lower", "agree within seed noise")
    return {
        "difference": late.effect,
        "difference_ci95": [late.low, late.high],
        "p_greater": late.p_greater,
        "p_less": late.p_less,
        "min_p": late.min_p,
        "verdict": verdict,
        "ci_only": ci_only,
        "readings": {
            r: {**e.to_dict(), "verdict": decide(e, f"{name} higher", f"{name} lower", "agree within seed noise")[0]}
            for r, e in effects.items()
        },
    }


def method_comparison(spec: ExperimentSpec, df: pd.DataFrame) -> list[dict[str, Any]]:
    """The methods under Specified Orchestration, side by side (issue 20's table).

    Per env and method with finished ``specified`` cells: the final return per seed, its mean and
    std, the mean of each cell's last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS`
    evaluations and the mean over every evaluation of the curve (averaged over seeds: how early
    it learns), the wall seconds of a cell (training and evaluations, from its last evaluation),
    and ``method - first`` against the grid's first method: on the verdict's reading (the last
    evaluations) with its Welch 95% CI, exact permutation p and verdict
    (:func:`~sb3_teampref.experiments.statistics.decide`: "higher", "lower" or "agree within
    seed noise"), and every reading beside it (``readings``). Runs of two methods are
    independent. Empty for a grid with one method.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    """
    rows: list[dict[str, Any]] = []
    final = _final(df)
    if len(spec.methods) < 2 or "specified" not in spec.conditions or final.empty:
        return rows
    readings = cell_readings(df)
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        here = readings[(readings.env_id == env_id) & (readings.condition == "specified")]
        groups = {m: here[here.method == m].sort_values("seed") for m in spec.methods}
        first = groups[spec.methods[0]]
        for method in spec.methods:
            runs = sub[sub.method == method].sort_values("seed")
            if runs.empty:
                continue
            values = runs.return_mean.to_numpy(dtype=float)
            entry = None
            if method != spec.methods[0] and not first.empty:
                entry = _difference_entry(_reading_effects(groups[method], first), method)
            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "final_return": dict(zip(runs.seed.tolist(), values.tolist(), strict=True)),
                    "mean": float(values.mean()),
                    "std": float(values.std()),
                    "late_mean": float(groups[method].late.mean()),
                    "curve_mean": float(groups[method].curve.mean()),
                    "wall_seconds": float(runs.wall_seconds.mean()),
                    "versus": spec.methods[0],
                    **(
                        entry
                        or {"difference": None, "difference_ci95": None, "verdict": None, "ci_only": False, "readings": None}
                    ),
                }
            )
    return rows


def reference_agreement(spec: ExperimentSpec, df: pd.DataFrame) -> list[dict[str, Any]]:
    """FastSAC against SB3's SAC, both on the true team reward: do they learn alike?

    Per env with finished ``fastsac`` and ``sac`` reference cells: the final returns per seed,
    and ``fastsac - sac`` of the means of each cell's last
    :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations (the verdict's
    reading; ``readings`` has the final evaluation and the curve too) with its Welch 95% CI and
    exact permutation p. *Agree within seed noise* unless
    :func:`~sb3_teampref.experiments.statistics.decide` finds one higher.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    """
    final = _final(df)
    rows: list[dict[str, Any]] = []
    if not {"sac", "fastsac"} <= set(spec.references) or final.empty:
        return rows
    readings = cell_readings(df)
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        runs = {m: sub[sub.method == m].sort_values("seed") for m in ("fastsac", "sac")}
        if any(r.empty for r in runs.values()):
            continue
        here = readings[(readings.env_id == env_id) & (readings.condition == "specified")]
        groups = {m: here[here.method == m].sort_values("seed") for m in ("fastsac", "sac")}
        returns = {m: r.return_mean.to_numpy(dtype=float) for m, r in runs.items()}
        rows.append(
            {
                "env_id": env_id,
                "final_return": {m: dict(zip(r.seed.tolist(), returns[m].tolist(), strict=True)) for m, r in runs.items()},
                "mean": {m: float(v.mean()) for m, v in returns.items()},
                "std": {m: float(v.std()) for m, v in returns.items()},
                "late_mean": {m: float(g.late.mean()) for m, g in groups.items()},
                **_difference_entry(_reading_effects(groups["fastsac"], groups["sac"]), "fastsac"),
            }
        )
    return rows
