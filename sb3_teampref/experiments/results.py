"""A grid's results table: every cell's evaluations in one tidy table, its readings and its scale.

:func:`collect_results` reads every cell's ``evaluations.json`` under a grid's output folder into
one table (:data:`RESULT_COLUMNS` and ``finished``), and :func:`load_results` reads a shipped
``results.csv`` back. A finished cell's curve is read three ways (:data:`READINGS`, by
:func:`cell_readings`): the verdicts' reading, each cell's mean over its last
:data:`LATE_EVALUATIONS` evaluations, fixed before the cells ran; its final evaluation; and the
mean over its curve. Each reading is taken under two protocols (:data:`PROTOCOLS`): with the real
human (the evaluations) and as the team trained (the training episodes).

The normalised score (:func:`normalised_readings`) is 0 for a random AI agent with the default
human and 1 for the expert's own AI half with it (the team sanity band,
:func:`~sb3_teampref.evaluation.team_sanity_band`), one band per env for every report
(:func:`shipped_sanity_bands`); for a domain without such an expert (a scripted default human), 1
is the final return of the grid's SAC reference on the true reward, and without that the domain
has no normalised score.

Whether two conditions' runs are paired by common random numbers is read off the table too
(:func:`runs_are_paired`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_teampref.experiments.cell import CELL_FILES, provenance, read_json
from sb3_teampref.experiments.spec import Cell, ExperimentSpec

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "LATE_EVALUATIONS",
    "PROTOCOLS",
    "READINGS",
    "RESULT_COLUMNS",
    "SANITY_BANDS",
    "cell_readings",
    "collect_results",
    "final_scores",
    "load_results",
    "normalised_readings",
    "runs_are_paired",
    "sanity_bands",
    "shipped_sanity_bands",
]

RESULT_COLUMNS = (
    "env_id",
    "condition",
    "method",
    "seed",
    "timestep",
    "return_mean",
    "return_std",
    "success_rate",
    "labels",
    "training_return_mean",
    "wall_seconds",
)
#: The verdicts' reading, fixed before the cells run: each finished cell's mean over its last
#: this many evaluations (more episodes than the final evaluation alone, and still late).
LATE_EVALUATIONS = 3
#: The readings of a cell's curve: the verdict's first, then the two beside it.
READINGS = {
    "late": f"mean of the last {LATE_EVALUATIONS} evaluations (the verdict)",
    "final": "final evaluation",
    "curve": "mean over the curve (area under it)",
}
#: The two protocols a claim is judged under: the column each reads, and its name.
PROTOCOLS = {
    "evaluation": ("return_mean", "with the real human"),
    "training": ("training_return_mean", "as the team trained"),
}
#: The one team sanity band per env that every report normalises with (package data).
SANITY_BANDS = Path(__file__).with_name("sanity_bands.json")
#: The reference learner whose final return is the ceiling of a domain without an expert.
_REFERENCE = "sac"
#: Env kwargs in which two conditions may differ and still be one run up to the budget step.
_AFTER_BUDGET_KWARGS = {"access_budget", "human_after_budget"}
#: The columns that name a cell.
_CELL_KEYS = ["env_id", "condition", "method", "seed"]


def collect_results(spec: ExperimentSpec, out: str | Path) -> pd.DataFrame:
    """The tidy table of every evaluation written so far, as a pandas ``DataFrame``.

    Its columns are :data:`RESULT_COLUMNS` plus ``finished`` (the cell has its ``result.json``).

    :param spec: the grid.
    :param out: its output folder (the cells' folders).
    """
    import pandas as pd

    rows = []
    for cell in spec.cells():
        folder = Path(out) / cell.key
        evaluations = read_json(folder / CELL_FILES["evaluations"]) or []
        finished = (folder / CELL_FILES["result"]).exists()
        for e in evaluations:
            rows.append(
                {
                    "env_id": cell.env_id,
                    "condition": cell.condition,
                    "method": cell.method,
                    "seed": cell.seed,
                    **{k: e.get(k) for k in RESULT_COLUMNS[4:]},
                    "finished": finished,
                }
            )
    return pd.DataFrame(rows, columns=[*RESULT_COLUMNS, "finished"])


def load_results(path: str | Path) -> pd.DataFrame:
    """A ``results.csv`` written by the report, as the ``DataFrame`` of :func:`collect_results`.

    A file from an earlier version lacks the newer columns (``training_return_mean``): they
    read as empty.

    :param path: the ``results.csv``.
    """
    import pandas as pd

    df = pd.read_csv(path)
    df["finished"] = df["finished"].astype(bool)
    columns = [*RESULT_COLUMNS, "finished"]
    return df.reindex(columns=[*columns, *(c for c in df.columns if c not in columns)])


# ---------------------------------------------------------------------- the sanity band
def shipped_sanity_bands(path: Path | None = None) -> dict[str, dict[str, Any]]:
    """The package's team sanity band per env (:data:`SANITY_BANDS`): the one every report uses.

    Each was computed once (5 episodes per reference agent) and says where (``computed_on``),
    which report first shipped it (``taken_from``), why that one where shipped reports
    disagreed (``why``) and the values they had (``other_values``).

    :param path: the bands file; default :data:`SANITY_BANDS`.
    """
    data = json.loads((SANITY_BANDS if path is None else path).read_text())
    return {env_id: band for env_id, band in data.items() if not env_id.startswith("_")}


def sanity_bands(
    spec: ExperimentSpec, cache: Path, n_episodes: int = 5, package: Path | None = None
) -> dict[str, dict[str, Any]]:
    """The team sanity band of each env of the grid: the package's, else computed once and kept.

    An env with a band in the package (:func:`shipped_sanity_bands`) always gets that band, so
    two reports never normalise one env differently. Another env's band is computed here (a
    rollout: like any, it differs with the CPU), recorded with where (``"computed_on"``:
    :func:`~sb3_teampref.experiments.cell.provenance` and the episodes) and kept in ``cache``,
    which then lists every band the report used (``"source"``: ``"package"`` or
    ``"computed by this report"``).

    :param spec: the grid.
    :param cache: the JSON file that keeps the bands (a report's ``sanity_band.json``).
    :param n_episodes: the episodes per reference agent of a band computed here.
    :param package: the package's bands file; default :data:`SANITY_BANDS`.
    """
    from sb3_teampref.evaluation import team_sanity_band

    shipped = shipped_sanity_bands(package)
    cached = read_json(cache) or {}
    bands: dict[str, dict[str, Any]] = {}
    for env_id in spec.envs:
        if env_id in shipped:
            bands[env_id] = {**shipped[env_id], "source": "package"}
        elif env_id in cached and cached[env_id].get("source") != "package":
            bands[env_id] = cached[env_id]
        else:
            bands[env_id] = team_sanity_band(env_id, n_episodes=n_episodes)
            bands[env_id]["computed_on"] = {**provenance(), "episodes": n_episodes}
            bands[env_id]["source"] = "computed by this report"
    kept = {k: v for k, v in cached.items() if k not in bands and isinstance(v, dict) and v.get("source") != "package"}
    record = {**kept, **bands}
    if record != cached:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(record, indent=1) + "\n")
    return bands


def _score_range(df: pd.DataFrame, env_id: str, band: dict[str, Any]) -> tuple[float, float] | None:
    """(floor, ceiling) of the normalised score on one env, or ``None`` if it has no ceiling."""
    floor = band["random_ai"]["mean"]
    if "expert_ai" in band:
        return floor, band["expert_ai"]["mean"]
    ref = _final(df[(df.env_id == env_id) & (df.method == _REFERENCE)])
    if ref.empty:
        return None
    return floor, float(ref.return_mean.mean())


# ---------------------------------------------------------------------- readings
def _last_evaluations(df: pd.DataFrame, n: int) -> pd.DataFrame:
    """The last ``n`` evaluations of each finished cell, whole rows."""
    done = df[df.finished.astype(bool)]  # (an empty table's column is of objects: a mask still)
    return done.sort_values("timestep", kind="stable").groupby(_CELL_KEYS).tail(n)


def _final(df: pd.DataFrame) -> pd.DataFrame:
    """The last evaluation of each finished cell: its whole row (a value it lacks stays NaN)."""
    return _last_evaluations(df, 1).sort_values(_CELL_KEYS).reset_index(drop=True)


def _group(frame: pd.DataFrame, env_id: str, condition: str, method: str) -> pd.DataFrame:
    """The rows of one env, condition and method, by seed."""
    return frame[(frame.env_id == env_id) & (frame.condition == condition) & (frame.method == method)].sort_values("seed")


def cell_readings(df: pd.DataFrame, column: str = "return_mean") -> pd.DataFrame:
    """Each finished cell's readings of ``column``, one row a cell (:data:`READINGS`).

    ``late``: the mean over its last :data:`LATE_EVALUATIONS` evaluations (the verdicts');
    ``final``: its last evaluation; ``curve``: the mean over all its evaluations (the area under
    the curve, the evaluations being evenly spaced). A reading over a row that lacks the value
    (a cell from before ``training_return_mean`` was recorded) is NaN.

    :param df: a results table (:func:`collect_results`).
    :param column: the column read (a protocol's, :data:`PROTOCOLS`).
    """
    import pandas as pd

    rows = []
    done = df[df.finished.astype(bool)].sort_values("timestep", kind="stable")
    for key, group in done.groupby(_CELL_KEYS, sort=True):
        values = group[column].to_numpy(dtype=float)
        rows.append(
            {
                **dict(zip(_CELL_KEYS, key, strict=True)),
                "late": float(np.mean(values[-LATE_EVALUATIONS:])),
                "final": float(values[-1]),
                "curve": float(np.mean(values)),
            }
        )
    return pd.DataFrame(rows, columns=[*_CELL_KEYS, *READINGS])


def normalised_readings(df: pd.DataFrame, bands: dict[str, dict[str, Any]], column: str = "return_mean") -> pd.DataFrame:
    """:func:`cell_readings` as normalised scores; an env without a ceiling is left out.

    :param df: a results table (:func:`collect_results`).
    :param bands: the team sanity band per env (:func:`sanity_bands`).
    :param column: the column read (a protocol's, :data:`PROTOCOLS`).
    """
    readings = cell_readings(df, column)
    keep = []
    for env_id, group in readings.groupby("env_id", sort=False):
        span = _score_range(df, env_id, bands[env_id])
        if span is None:
            continue
        group = group.copy()
        group[list(READINGS)] = (group[list(READINGS)] - span[0]) / (span[1] - span[0])
        keep.append(group)
    if not keep:
        return readings.iloc[0:0]
    import pandas as pd

    return pd.concat(keep, ignore_index=True)


def final_scores(df: pd.DataFrame, bands: dict[str, dict[str, Any]]) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """Final normalised scores: ``{(method, condition): {env_id: scores over seeds}}``.

    :param df: a results table (:func:`collect_results`).
    :param bands: the team sanity band per env (:func:`sanity_bands`).
    """
    return _scores_by_group(normalised_readings(df, bands), "final")


def _scores_by_group(readings: pd.DataFrame, reading: str) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """One reading of each ``(method, condition)``: ``{env_id: scores over seeds}``."""
    scores: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for (method, condition, env_id), group in readings.groupby(["method", "condition", "env_id"]):
        scores.setdefault((method, condition), {})[env_id] = group.sort_values("seed")[reading].to_numpy(dtype=float)
    return scores


# ---------------------------------------------------------------------- paired runs
def _differs_only_after_the_budget(spec: ExperimentSpec, env_id: str, method: str, a: str, b: str) -> float | None:
    """The budget step up to which conditions ``a`` and ``b`` run alike, or ``None``.

    Two conditions can be one run up to a step only when their env kwargs differ in nothing but
    the access budget and the human after it, and one budget ends before the last step.
    """
    if a == b or a not in spec.conditions or b not in spec.conditions:
        return None
    kwargs = [spec.env_kwargs(Cell(env_id, c, method, 0)) for c in (a, b)]
    keys = set(kwargs[0]) | set(kwargs[1])
    if any(kwargs[0].get(k) != kwargs[1].get(k) for k in keys - _AFTER_BUDGET_KWARGS):
        return None
    budget = min(float(k.get("access_budget", 1.0)) for k in kwargs)
    if budget >= 1.0:
        return None
    return round(budget * spec.n_timesteps[env_id])


def runs_are_paired(spec: ExperimentSpec, df: pd.DataFrame, env_id: str, method: str, a: str, b: str) -> bool:
    """Whether the finished runs of conditions ``a`` and ``b`` (one env and method) are paired.

    Paired by common random numbers: the same seed of two conditions that differ only after the
    access budget (``specified``, ``partial_access``, ``partial_access_bc``) is one run up to
    the budget step where the code makes it so. Checked on the data, not assumed: both have the
    same seeds, and every seed's evaluations up to the budget step are there and equal to the
    last digit. Cells made before the code paired them (the shipped ``partial_access_bc`` cells)
    fail the check, and are compared as independent runs.

    :param spec: the grid.
    :param df: its results table (:func:`collect_results`).
    :param env_id: the env.
    :param method: the method.
    :param a: one condition.
    :param b: the other.
    """
    end = _differs_only_after_the_budget(spec, env_id, method, a, b)
    if end is None:
        return False
    done = df[df.finished & (df.env_id == env_id) & (df.method == method)]
    runs = {c: done[done.condition == c] for c in (a, b)}
    seeds = set(runs[a].seed)
    if seeds != set(runs[b].seed) or len(seeds) < 2:
        return False
    for seed in seeds:
        before = [r[(r.seed == seed) & (r.timestep <= end)].sort_values("timestep") for r in runs.values()]
        if before[0].empty or before[0].timestep.tolist() != before[1].timestep.tolist():
            return False
        if before[0].return_mean.tolist() != before[1].return_mean.tolist():
            return False
    return True
