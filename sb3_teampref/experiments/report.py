"""The report of a grid: one tidy table, the paper's figures, an aggregate with CIs, and claims.

:func:`write_report` reads every cell's ``evaluations.json`` under the output folder and writes

* ``results.csv``: one row per cell and evaluation (:data:`RESULT_COLUMNS`, and ``finished``);
* ``figure4.png/.pdf``: a row per env; columns (a) flexible vs specified, (b) no access,
  (c) partial access (each against specified, dotted); a line per method, mean +/- std over
  seeds; SB3 SAC on the true reward in grey where the grid has it; dash-dotted, where the cells
  recorded it, the team as it trains (``training_return_mean``: the training episodes, with the
  human who acted);
* ``figure5.png/.pdf``: a panel per env, the methods under Specified Orchestration (where it has
  more than one curve);
* ``aggregate.png/.pdf``: the IQM and 95% stratified-bootstrap CIs (``rliable``) of the final
  normalised score per method and condition;
* ``claims.md``: per claim of the paper, the numbers measured, their CIs, the scale, a verdict
  (claim 3's drop is read on the evaluations, and in a note on the team as it trains);
  and, where the grid has ``partial_access_bc`` with ``partial_access`` and ``specified``, the
  share of the gap that the behaviour-cloned human closes (:func:`bc_gap_closed`, beyond the
  paper), also as ``human_model_gap.json``;
* where the grid has both references, ``sac`` and ``fastsac``: whether FastSAC learns as SB3's
  SAC does (:func:`reference_agreement`, in ``claims.md`` and ``references.png/.pdf``).
* where the grid has more than one method under Specified Orchestration: each method's final
  returns per seed, the mean over its evaluations, its cost, and its difference to the grid's
  first method with a CI (:func:`method_comparison`, in ``claims.md`` and ``methods.json``).

The normalised score is 0 for a random AI agent with the default human and 1 for the expert's
own AI half with it (the team sanity band, :func:`~sb3_teampref.evaluation.team_sanity_band`);
for a domain without such an expert (a scripted default human), 1 is the final return of the
grid's SAC reference on the true reward, and without that the domain is left out of the
aggregate. Only finished cells enter the aggregate and the claims; the figures also draw the
evaluations of unfinished cells so far.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.experiments.cell import CELL_FILES, provenance, read_json
from sb3_teampref.experiments.spec import Cell, ExperimentSpec

__all__ = [
    "BC_GAP_TARGET",
    "LATE_EVALUATIONS",
    "NEAR_OPTIMAL",
    "RESULT_COLUMNS",
    "Claim",
    "bc_gap_closed",
    "claims_markdown",
    "collect_results",
    "evaluate_claims",
    "final_scores",
    "load_results",
    "method_comparison",
    "plot_aggregate",
    "plot_curves",
    "plot_figure4",
    "plot_figure5",
    "plot_references",
    "reference_agreement",
    "render_report",
    "sanity_bands",
    "write_report",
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
#: Claim 5's threshold: a normalised score of at least this is "near-optimal".
NEAR_OPTIMAL = 0.9
#: The share of the gap between random actions after the budget and full access that the
#: behaviour-cloned human should close (issue 15's target).
BC_GAP_TARGET = 0.5
#: Evaluations per cell in the gap share's late estimate (beside the verdict's last evaluation).
LATE_EVALUATIONS = 3
#: Figure 4's columns: the condition each one sets against Specified Orchestration; the last,
#: beyond the paper, also draws ``partial_access`` (random actions after the budget), dashed.
FIGURE4_COLUMNS = (
    ("flexible", "(a) Human Flexibility"),
    ("no_access", "(b) no access"),
    ("partial_access", "(c) partial access"),
    ("partial_access_bc", "(d) partial access, cloned human after"),
)
_METHOD_COLORS = {"pebble": "tab:blue", "rune": "tab:red", "surf": "tab:green"}
_REFERENCE = "sac"
_BOOTSTRAP_REPS = 5000


def collect_results(spec: ExperimentSpec, out: str | Path):
    """The tidy table of every evaluation written so far, as a pandas ``DataFrame``.

    Its columns are :data:`RESULT_COLUMNS` plus ``finished`` (the cell has its ``result.json``).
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


def load_results(path: str | Path):
    """A ``results.csv`` written by :func:`write_report`, as the ``DataFrame`` of :func:`collect_results`.

    A file from an earlier version lacks the newer columns (``training_return_mean``): they
    read as empty.
    """
    import pandas as pd

    df = pd.read_csv(path)
    df["finished"] = df["finished"].astype(bool)
    columns = [*RESULT_COLUMNS, "finished"]
    return df.reindex(columns=[*columns, *(c for c in df.columns if c not in columns)])


def sanity_bands(spec: ExperimentSpec, cache: Path, n_episodes: int = 5) -> dict[str, dict[str, Any]]:
    """The team sanity band of each env of the grid, computed once and kept in ``cache``.

    A band computed here records where (``"computed_on"``: :func:`~sb3_teampref.experiments.cell.provenance`
    and the episodes): like any rollout, it differs with the CPU, so normalised scores compare
    within one report, against one band.
    """
    from sb3_teampref.evaluation import team_sanity_band

    bands = read_json(cache) or {}
    missing = [e for e in spec.envs if e not in bands]
    for env_id in missing:
        bands[env_id] = team_sanity_band(env_id, n_episodes=n_episodes)
        bands[env_id]["computed_on"] = {**provenance(), "episodes": n_episodes}
    if missing:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(bands, indent=1) + "\n")
    return bands


def _score_range(df, env_id: str, band: dict[str, Any]) -> tuple[float, float] | None:
    """(floor, ceiling) of the normalised score on one env, or ``None`` if it has no ceiling."""
    floor = band["random_ai"]["mean"]
    if "expert_ai" in band:
        return floor, band["expert_ai"]["mean"]
    ref = _final(df[(df.env_id == env_id) & (df.method == _REFERENCE)])
    if ref.empty:
        return None
    return floor, float(ref.return_mean.mean())


_CELL_KEYS = ["env_id", "condition", "method", "seed"]


def _last_evaluations(df, n: int):
    """The last ``n`` evaluations of each finished cell, whole rows."""
    done = df[df.finished]
    return done.sort_values("timestep", kind="stable").groupby(_CELL_KEYS).tail(n)


def _final(df):
    """The last evaluation of each finished cell: its whole row (a value it lacks stays NaN)."""
    return _last_evaluations(df, 1).sort_values(_CELL_KEYS).reset_index(drop=True)


def _late(df, n: int = LATE_EVALUATIONS):
    """Each finished cell's mean evaluation return over its last ``n`` evaluations (a row a cell)."""
    return _last_evaluations(df, n).groupby(_CELL_KEYS, as_index=False).return_mean.mean()


def final_scores(df, bands: dict[str, dict[str, Any]]) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """Final normalised scores: ``{(method, condition): {env_id: scores over seeds}}``."""
    final = _final(df)
    scores: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for (method, condition, env_id), group in final.groupby(["method", "condition", "env_id"]):
        span = _score_range(df, env_id, bands[env_id])
        if span is None:
            continue
        floor, ceiling = span
        values = (group.sort_values("seed").return_mean.to_numpy(dtype=float) - floor) / (ceiling - floor)
        scores.setdefault((method, condition), {})[env_id] = values
    return scores


def _matrix(per_env: dict[str, np.ndarray], envs: Sequence[str] | None = None) -> np.ndarray | None:
    """``(runs x tasks)`` for rliable: the envs asked for, truncated to their common seed count."""
    envs = [e for e in (envs or per_env) if e in per_env]
    if not envs:
        return None
    n = min(len(per_env[e]) for e in envs)
    if n == 0:
        return None
    return np.stack([per_env[e][:n] for e in envs], axis=1)


def _iqm_ci(matrices: dict[str, np.ndarray], seed: int = 0) -> dict[str, tuple[float, float, float]]:
    """IQM and its 95% stratified-bootstrap CI (rliable) of each ``(runs x tasks)`` matrix."""
    from rliable import library as rly
    from rliable import metrics

    if not matrices:
        return {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # arch's random_state deprecation, inside rliable
        point, interval = rly.get_interval_estimates(
            matrices,
            lambda x: np.array([metrics.aggregate_iqm(x)]),
            reps=_BOOTSTRAP_REPS,
            random_state=np.random.RandomState(seed),
        )
    return {k: _estimate(point[k][0], interval[k][:, 0], len(m)) for k, m in matrices.items()}


def _estimate(point: float, interval: np.ndarray, n_runs: int) -> tuple[float, float, float]:
    """(point, low, high); a single run has no CI (NaN bounds: every verdict is inconclusive)."""
    if n_runs < 2:
        return float(point), float("nan"), float("nan")
    return float(point), float(interval[0]), float(interval[1])


def _mean_ci(values: np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """Mean and 95% bootstrap CI (rliable, over runs) of paired differences."""
    from rliable import library as rly

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        point, interval = rly.get_interval_estimates(
            {"d": values.reshape(-1, 1)},
            lambda x: np.array([np.mean(x)]),
            reps=_BOOTSTRAP_REPS,
            random_state=np.random.RandomState(seed),
        )
    return _estimate(point["d"][0], interval["d"][:, 0], len(values))


def _independent_ci(statistic, samples: Sequence[np.ndarray], seed: int = 0) -> tuple[float, float, float]:
    """``statistic(*samples)`` and its 95% percentile-bootstrap CI, each sample resampled on its
    own (``scipy.stats.bootstrap``: the samples are independent runs, not paired by seed)."""
    from scipy import stats

    point = float(statistic(*samples, axis=-1))
    if min(len(x) for x in samples) < 2:
        return point, float("nan"), float("nan")
    with np.errstate(divide="ignore", invalid="ignore"):
        result = stats.bootstrap(
            tuple(samples),
            statistic,
            n_resamples=_BOOTSTRAP_REPS,
            method="percentile",
            vectorized=True,
            rng=np.random.default_rng(seed),
        )
    return point, float(result.confidence_interval.low), float(result.confidence_interval.high)


def _gap_share(bc: np.ndarray, random: np.ndarray, full: np.ndarray, axis: int = -1) -> np.ndarray:
    """``(mean(bc) - mean(random)) / (mean(full) - mean(random))``."""
    return (bc.mean(axis) - random.mean(axis)) / (full.mean(axis) - random.mean(axis))


def _difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """``mean(a) - mean(b)``."""
    return a.mean(axis) - b.mean(axis)


def _per_condition(frame, conditions: Sequence[str], column: str) -> list[np.ndarray]:
    """``column`` of each condition's rows, in seed order."""
    return [frame[frame.condition == c].sort_values("seed")[column].to_numpy(dtype=float) for c in conditions]


def _mean_std(conditions: Sequence[str], values) -> dict[str, dict[str, float]]:
    """``{condition: {"mean": ..., "std": ...}}`` of each condition's values."""
    return {c: {"mean": float(v.mean()), "std": float(v.std())} for c, v in zip(conditions, values, strict=True)}


def _return_differences(bc: np.ndarray, random: np.ndarray, full: np.ndarray) -> dict[str, list[float]]:
    """``bc - random`` and ``full - random`` of the means, each ``[point, low, high]`` with its
    95% bootstrap CI (each condition resampled over its own seeds)."""
    return {
        "bc_minus_random": list(_independent_ci(_difference, (bc, random))),
        "full_minus_random": list(_independent_ci(_difference, (full, random))),
    }


def bc_gap_closed(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """The share of the gap that a behaviour-cloned human closes after the access budget.

    Per env and method with finished ``partial_access_bc``, ``partial_access`` and ``specified``
    cells: ``(bc - random) / (full - random)`` of the mean final returns, where *random* is
    ``partial_access`` (random human actions after the budget, the paper) and *full* is
    ``specified``; 0 means BC is no better than random actions, 1 that it matches full access.
    Its 95% CI is a percentile bootstrap with each condition resampled over its own seeds.
    The verdict on :data:`BC_GAP_TARGET`: *met* when the CI lies at or above it, *not met* when
    below, *inconclusive* when it straddles it. The final returns are the evaluations' (with the
    real human, who is what the team meets after training); ``training_gap_closed`` is the same
    share of the training episodes' true return since the previous evaluation (the human who
    acted: the real one, random actions or the model), ``None`` where a cell did not record it.
    ``late_gap_closed`` is the share of each cell's mean over its last :data:`LATE_EVALUATIONS`
    evaluations: more episodes a cell, so less noise, but not the verdict's statistic.

    A share is a ratio, and means nothing where its denominator does not stand apart from 0:
    ``return_differences`` gives, for each reading, ``bc - random`` and ``full - random`` in
    return units with their 95% CIs (``[point, low, high]``). Where the CI of ``full - random``
    reaches 0, full access is not shown to beat random actions, there is no gap to close, and
    the verdict is *inconclusive (no gap)*, whatever the share's CI says.
    """
    final = _final(df)
    rows = []
    conditions = ("partial_access_bc", "partial_access", "specified")
    if not set(conditions) <= set(spec.conditions) or final.empty:
        return rows
    late = _late(df)
    for env_id in spec.envs:
        for method in spec.methods:
            sub = final[(final.env_id == env_id) & (final.method == method)]
            returns = dict(zip(conditions, _per_condition(sub, conditions, "return_mean"), strict=True))
            if any(len(v) == 0 for v in returns.values()):
                continue
            est = _independent_ci(_gap_share, tuple(returns.values()))
            late_sub = late[(late.env_id == env_id) & (late.method == method)]
            late_returns = _per_condition(late_sub, conditions, "return_mean")
            late_est = _independent_ci(_gap_share, late_returns)
            training = _per_condition(sub, conditions, "training_return_mean")
            trained = None if any(np.isnan(v).any() for v in training) else _independent_ci(_gap_share, training)
            differences = {
                reading: None if values is None else _return_differences(*values)
                for reading, values in (
                    ("evaluation", tuple(returns.values())),
                    ("as_it_trains", None if trained is None else training),
                    ("last_evaluations", late_returns),
                )
            }
            if np.isnan(est[1]):
                verdict = "inconclusive (one seed: no CI)"
            elif differences["evaluation"]["full_minus_random"][1] <= 0:
                verdict = "inconclusive (no gap: full access is within seed noise of random actions)"
            else:
                verdict = "met" if est[1] >= BC_GAP_TARGET else "not met" if est[2] < BC_GAP_TARGET else "inconclusive"
            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "seeds": {c: sub[sub.condition == c].seed.sort_values().tolist() for c in conditions},
                    "final_return": _mean_std(conditions, returns.values()),
                    "gap_closed": est[0],
                    "gap_closed_ci95": [est[1], est[2]],
                    "training_final_return": None if trained is None else _mean_std(conditions, training),
                    "training_gap_closed": None if trained is None else trained[0],
                    "training_gap_closed_ci95": None if trained is None else [trained[1], trained[2]],
                    "late_evaluations": LATE_EVALUATIONS,
                    "late_final_return": _mean_std(conditions, late_returns),
                    "late_gap_closed": late_est[0],
                    "late_gap_closed_ci95": [late_est[1], late_est[2]],
                    "return_differences": differences,
                    "target": BC_GAP_TARGET,
                    "verdict": verdict,
                }
            )
    return rows


def _difference_verdict(est: tuple[float, float, float], name: str) -> str:
    """The verdict on ``mean(name) - mean(other)`` and its CI: apart from 0 or within seed noise."""
    if np.isnan(est[1]):
        return "inconclusive (one seed: no CI)"
    if est[1] <= 0 <= est[2]:
        return "agree within seed noise"
    return f"{name} higher" if est[1] > 0 else f"{name} lower"


def method_comparison(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """The methods under Specified Orchestration, side by side (issue 20's table).

    Per env and method with finished ``specified`` cells: the final return per seed, its mean and
    std, the mean over every evaluation of the curve (averaged over seeds: how early it learns),
    the wall seconds of a cell (training and evaluations, from its last evaluation), and
    ``method - first`` of the mean final returns against the grid's first method with a 95%
    bootstrap CI (each resampled over its seeds) and a verdict (:func:`reference_agreement`'s).
    Empty for a grid with one method.
    """
    rows: list[dict[str, Any]] = []
    final = _final(df)
    if len(spec.methods) < 2 or "specified" not in spec.conditions or final.empty:
        return rows
    done = df[df.finished & (df.condition == "specified")]
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        returns = {m: sub[sub.method == m].sort_values("seed") for m in spec.methods}
        first = returns[spec.methods[0]].return_mean.to_numpy(dtype=float)
        for method, runs in returns.items():
            if runs.empty:
                continue
            values = runs.return_mean.to_numpy(dtype=float)
            curve = done[(done.env_id == env_id) & (done.method == method)].groupby("seed").return_mean.mean()
            est = None if method == spec.methods[0] or len(first) == 0 else _independent_ci(_difference, (values, first))
            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "final_return": dict(zip(runs.seed.tolist(), values.tolist(), strict=True)),
                    "mean": float(values.mean()),
                    "std": float(values.std()),
                    "curve_mean": float(curve.mean()),
                    "wall_seconds": float(runs.wall_seconds.mean()),
                    "versus": spec.methods[0],
                    "difference": None if est is None else est[0],
                    "difference_ci95": None if est is None else [est[1], est[2]],
                    "verdict": None if est is None else _difference_verdict(est, method),
                }
            )
    return rows


def reference_agreement(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """FastSAC against SB3's SAC, both on the true team reward: do they learn alike?

    Per env with finished ``fastsac`` and ``sac`` reference cells: the final returns per seed,
    and ``fastsac - sac`` of their means with a 95% bootstrap CI. *Agree within seed noise*
    when the CI holds 0; otherwise the sign says which learned better.
    """
    final = _final(df)
    rows: list[dict[str, Any]] = []
    if not {"sac", "fastsac"} <= set(spec.references) or final.empty:
        return rows
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        runs = {m: sub[sub.method == m].sort_values("seed") for m in ("fastsac", "sac")}
        if any(r.empty for r in runs.values()):
            continue
        returns = {m: r.return_mean.to_numpy(dtype=float) for m, r in runs.items()}
        est = _independent_ci(_difference, (returns["fastsac"], returns["sac"]))
        rows.append(
            {
                "env_id": env_id,
                "final_return": {m: dict(zip(r.seed.tolist(), returns[m].tolist(), strict=True)) for m, r in runs.items()},
                "mean": {m: float(v.mean()) for m, v in returns.items()},
                "std": {m: float(v.std()) for m, v in returns.items()},
                "difference": est[0],
                "difference_ci95": [est[1], est[2]],
                "verdict": _difference_verdict(est, "fastsac"),
            }
        )
    return rows


def _verdict(a: tuple[float, float, float], b: tuple[float, float, float]) -> str:
    """``a > b``: holds when a's CI lies above b's, does not hold when below, else inconclusive."""
    if a[1] > b[2]:
        return "holds"
    if a[2] < b[1]:
        return "does not hold"
    return "inconclusive"


def _combine(verdicts: Sequence[str]) -> str:
    if not verdicts:
        return "not measured"
    if all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "does not hold" for v in verdicts):
        return "does not hold"
    return "inconclusive"


def _drop_at(cell_df, end: int, span: tuple[float, float], column: str) -> tuple[tuple[float, float, float], str] | None:
    """Per seed, ``column`` at the last evaluation at or before step ``end`` minus the next one,
    normalised by ``span``; the mean with its CI and a verdict (``None``: no seed has both)."""
    drops = []
    for _, seed_df in cell_df[cell_df[column].notna()].groupby("seed"):
        before = seed_df[seed_df.timestep <= end].sort_values("timestep")
        after = seed_df[seed_df.timestep > end].sort_values("timestep")
        if not before.empty and not after.empty:
            drops.append((before[column].iloc[-1] - after[column].iloc[0]) / (span[1] - span[0]))
    if not drops:
        return None
    est = _mean_ci(np.array(drops))
    return est, "holds" if est[1] > 0 else "does not hold" if est[2] < 0 else "inconclusive"


def _fmt(x: tuple[float, float, float]) -> str:
    if np.isnan(x[1]):
        return f"{x[0]:.2f} (one seed: no CI)"
    return f"{x[0]:.2f} [{x[1]:.2f}, {x[2]:.2f}]"


@dataclass
class Claim:
    """One claim of the paper, as measured: ``rows`` are (what, measured value with its CI)."""

    number: int
    text: str
    verdict: str
    rows: list[tuple[str, str]]
    note: str = ""


def evaluate_claims(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]]) -> list[Claim]:
    """The paper's five claims (sections 6.3, 6.4) against the finished cells of the grid."""
    scores = final_scores(df, bands)
    methods = spec.methods
    claims = []

    def pairwise(cond_a: str, cond_b: str, envs: Sequence[str] | None = None) -> tuple[list[str], list[tuple[str, str]]]:
        verdicts, rows = [], []
        for method in methods:
            a, b = scores.get((method, cond_a)), scores.get((method, cond_b))
            if not a or not b:
                continue
            common = [e for e in (envs or spec.envs) if e in a and e in b]
            if not common:
                continue
            est = _iqm_ci({cond_a: _matrix(a, common), cond_b: _matrix(b, common)})
            verdict = _verdict(est[cond_a], est[cond_b])
            verdicts.append(verdict)
            rows.append(
                (
                    f"{method}: {cond_a} vs {cond_b} ({', '.join(common)})",
                    f"{_fmt(est[cond_a])} vs {_fmt(est[cond_b])}: {verdict}",
                )
            )
        return verdicts, rows

    v, rows = pairwise("specified", "flexible")
    claims.append(Claim(1, "Specified Orchestration beats Human Flexibility with 3 policies.", _combine(v), rows))
    v, rows = pairwise("specified", "no_access")
    claims.append(Claim(2, "No access falls below Specified Orchestration, for every method.", _combine(v), rows))

    # 3: the drop when access ends (paired per seed), then partial between no access and full access.
    final = df.copy()
    verdicts, rows, notes = [], [], []
    for method in methods:
        for env_id in spec.envs:
            if "partial_access" not in spec.conditions:
                continue
            cell_df = final[
                (final.env_id == env_id) & (final.method == method) & (final.condition == "partial_access") & final.finished
            ]
            if cell_df.empty:
                continue
            budget = spec.env_kwargs(Cell(env_id, "partial_access", method, 0)).get("access_budget", 1.0)
            end = round(budget * spec.n_timesteps[env_id])
            span = _score_range(df, env_id, bands[env_id])
            if span is None:
                continue
            drop = _drop_at(cell_df, end, span, "return_mean")
            if drop is not None:
                verdicts.append(drop[1])
                rows.append(
                    (
                        f"{method} on {env_id}: score at the last evaluation with access (step <= {end}) minus the next one",
                        f"drop {_fmt(drop[0])}: {drop[1]}",
                    )
                )
            drop = _drop_at(cell_df, end, span, "training_return_mean")
            if drop is not None:
                notes.append(
                    f"{method} on {env_id}, the team as it trains (training episodes' true return, with the human "
                    f"who acted: random actions after the budget), last window with access minus the next: "
                    f"drop {_fmt(drop[0])}: {drop[1]}."
                )
        a, lo, hi = (scores.get((method, c)) for c in ("partial_access", "no_access", "specified"))
        if a and lo and hi:
            common = [e for e in spec.envs if e in a and e in lo and e in hi]
            if common:
                est = _iqm_ci({c: _matrix(s, common) for c, s in (("partial", a), ("none", lo), ("full", hi))})
                between = _combine([_verdict(est["partial"], est["none"]), _verdict(est["full"], est["partial"])])
                verdicts.append(between)
                rows.append(
                    (
                        f"{method}: final score, no access < partial < full ({', '.join(common)})",
                        f"{_fmt(est['none'])} < {_fmt(est['partial'])} < {_fmt(est['full'])}: {between}",
                    )
                )
    if notes:
        notes.insert(
            0,
            "The verdict reads the evaluations, with the real human. The paper's curves may show the team as it "
            "trains instead, where the human's actions turn random when the budget ends:",
        )
    claims.append(
        Claim(
            3,
            "Partial access drops once access ends, and ends between no access and full access.",
            _combine(verdicts),
            rows,
            note=" ".join(notes),
        )
    )

    fig5_envs = ["MAWalker-v0", "MAHopper-v0", "MAAnt-v0", "MASwimmer-v0"]
    verdicts, rows = [], []
    rune = scores.get(("rune", "specified"))
    for other in ("surf", "pebble"):
        b = scores.get((other, "specified"))
        if not rune or not b:
            continue
        common = [e for e in fig5_envs if e in rune and e in b]
        if not common:
            continue
        est = _iqm_ci({"rune": _matrix(rune, common), other: _matrix(b, common)})
        verdict = _verdict(est["rune"], est[other])
        verdicts.append(verdict)
        rows.append((f"rune vs {other} ({', '.join(common)})", f"{_fmt(est['rune'])} vs {_fmt(est[other])}: {verdict}"))
    claims.append(
        Claim(
            4,
            "Under Specified Orchestration, RUNE >= SURF and PEBBLE on Walker, Hopper, Ant and Swimmer.",
            _combine(verdicts),
            rows,
            note="holds: RUNE's CI above the other's; inconclusive: the CIs overlap (equal within noise).",
        )
    )

    verdicts, rows = [], []
    for method in methods:
        s = scores.get((method, "specified"))
        if not s:
            continue
        est = _iqm_ci({method: _matrix(s)})[method]
        verdict = "holds" if est[1] >= NEAR_OPTIMAL else "does not hold" if est[2] < NEAR_OPTIMAL else "inconclusive"
        verdicts.append(verdict)
        rows.append(
            (f"{method}: final normalised score ({', '.join(s)})", f"{_fmt(est)} (near-optimal: >= {NEAR_OPTIMAL}): {verdict}")
        )
    claims.append(
        Claim(
            5,
            "Under Specified Orchestration, all three methods reach near-optimal returns.",
            _combine(verdicts)
            if len(verdicts) == 3
            else ("not measured" if not verdicts else _combine(verdicts) + " (for the methods run)"),
            rows,
        )
    )
    return claims


def _scale(spec: ExperimentSpec, df) -> str:
    done = df[df.finished].groupby(["env_id", "condition", "method", "seed"]).ngroups if not df.empty else 0
    steps = ", ".join(f"{e} {n:,}" for e, n in spec.n_timesteps.items())
    return (
        f"Grid `{spec.name}`: {done} of {len(spec.cells())} cells finished; envs and steps: {steps}; "
        f"methods {spec.methods}; conditions {list(spec.conditions)}; seeds {spec.seeds}; profile `{Path(spec.profile).name}`"
        + (f"; params {spec.params}" if spec.params else "")
        + f"; {spec.eval_episodes} evaluation episodes with the real human and full access."
    )


def claims_markdown(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]]) -> str:
    """``claims.md``: a summary table of final returns, then each claim with its verdict."""
    claims = evaluate_claims(spec, df, bands)
    lines = [f"# Claims of the paper, measured: `{spec.name}`", "", _scale(spec, df), ""]
    lines += [
        "Scores are normalised per env: 0 = random AI agent with the default human, 1 = the expert's own AI half "
        "(or the SAC reference where there is no expert). Estimates are IQMs over seeds (and envs) with 95% "
        "stratified-bootstrap CIs (rliable). Verdict: *holds* when the CIs are apart in the claimed direction, "
        "*does not hold* when apart the other way, *inconclusive* when they overlap.",
        "",
        "| # | claim | verdict |",
        "|---|---|---|",
    ]
    lines += [f"| {c.number} | {c.text} | **{c.verdict}** |" for c in claims]
    lines += [
        "",
        "## Final returns",
        "",
        "| env | condition | method | seeds | final return (mean ± std) | labels |",
        "|---|---|---|---|---|---|",
    ]
    final = _final(df)
    for (env_id, condition, method), g in final.groupby(["env_id", "condition", "method"], sort=False):
        labels = "" if g.labels.isna().all() else f"{g.labels.mean():.0f}"
        returns = f"{g.return_mean.mean():.0f} ± {g.return_mean.std(ddof=0):.0f}"
        lines.append(f"| {env_id} | {condition} | {method} | {len(g)} | {returns} | {labels} |")
    for env_id in spec.envs:
        band = bands.get(env_id, {})
        parts = [f"{k} {band[k]['mean']:.0f} ± {band[k]['std']:.0f}" for k in ("random_ai", "expert_ai") if k in band]
        where = band.get("computed_on")
        if where:
            parts.append(f"computed on {where['cpu']} ({where['cpu_capability']}) at {str(where['git_commit'])[:7]}")
        lines.append(f"\nSanity band, {env_id}: {'; '.join(parts)}.")
    for c in claims:
        lines += ["", f"## Claim {c.number}: {c.verdict}", "", c.text, ""]
        if c.rows:
            lines += ["| comparison | measured (IQM [95% CI]) |", "|---|---|"] + [f"| {a} | {b} |" for a, b in c.rows]
        else:
            lines.append("Not measured by this grid (the cells it needs are not in it, or not finished).")
        if c.note:
            lines += ["", c.note]
    agreement = reference_agreement(spec, df)
    if agreement:
        lines += [
            "",
            "## FastSAC against SB3's SAC",
            "",
            "Both on the true team reward with the default human and full access, the same hyperparameters. "
            "Difference: fastsac - sac of the mean final returns, with a 95% bootstrap CI (each resampled over "
            "its seeds).",
            "",
            "| env | SB3 SAC per seed | FastSAC per seed | SB3 SAC | FastSAC | difference [95% CI] | verdict |",
            "|---|---|---|---|---|---|---|",
        ]
        for row in agreement:
            per_seed = [", ".join(f"{v:.0f}" for v in row["final_return"][m].values()) for m in ("sac", "fastsac")]
            means = [f"{row['mean'][m]:.0f} ± {row['std'][m]:.0f}" for m in ("sac", "fastsac")]
            low, high = row["difference_ci95"]
            ci = "" if np.isnan(low) else f" [{low:.0f}, {high:.0f}]"
            lines.append(
                f"| {row['env_id']} | {per_seed[0]} | {per_seed[1]} | {means[0]} | {means[1]} | "
                f"{row['difference']:.0f}{ci} | {row['verdict']} |"
            )
    methods = method_comparison(spec, df)
    if methods:
        lines += [
            "",
            "## The methods under Specified Orchestration",
            "",
            f"Difference: method - {spec.methods[0]} of the mean final returns, with a 95% bootstrap CI (each "
            "resampled over its seeds). Mean over the curve: every evaluation's return, averaged per seed, then "
            "over seeds. Minutes: a cell's wall time (training and evaluations).",
            "",
            "| env | method | final return per seed | final return (mean ± std) | mean over the curve | minutes "
            "per cell | difference [95% CI] | verdict |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for row in methods:
            per_seed = ", ".join(f"{v:.0f}" for v in row["final_return"].values())
            if row["difference"] is None:
                difference, verdict = "", ""
            else:
                low, high = row["difference_ci95"]
                difference = f"{row['difference']:.0f}" + ("" if np.isnan(low) else f" [{low:.0f}, {high:.0f}]")
                verdict = row["verdict"]
            lines.append(
                f"| {row['env_id']} | {row['method']} | {per_seed} | {row['mean']:.0f} ± {row['std']:.0f} | "
                f"{row['curve_mean']:.0f} | {row['wall_seconds'] / 60:.0f} | {difference} | {verdict} |"
            )
    gap = bc_gap_closed(spec, df)
    if gap:
        lines += [
            "",
            "## Beyond the paper: a behaviour-cloned human after the budget",
            "",
            "The share of the gap between random human actions after the access budget (`partial_access`, the "
            "paper) and full access (`specified`) that the cloned human closes (`partial_access_bc`): "
            "(bc - random) / (full - random) of the mean final returns, with a 95% bootstrap CI (each condition "
            f"resampled over its seeds). Target: at least {BC_GAP_TARGET:.0%}. The evaluations play with the real "
            "human; *as it trains* is the same share of the training episodes since the last-but-one evaluation, "
            "with the human who acted (after the budget: random actions or the cloned human); *last "
            f"{LATE_EVALUATIONS} evaluations* is the share of each cell's mean over its last {LATE_EVALUATIONS} "
            "evaluations (more episodes a cell, less noise). The verdict reads the last evaluation alone.",
            "",
            "A share is a ratio: it means nothing where the gap itself, full - random, does not stand apart from 0. "
            "So the returns gained over random actions are given too, with their CIs; where full - random's CI "
            "reaches 0, the verdict is inconclusive whatever the share's CI says.",
            "",
            "| env | method | returns | random after budget | cloned human after budget | full access "
            "| cloned - random [95% CI] | full - random [95% CI] | gap closed [95% CI] | target |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in gap:
            for label, reading, returns, share, ci95 in (
                ("evaluation", "evaluation", row["final_return"], row["gap_closed"], row["gap_closed_ci95"]),
                (
                    "as it trains",
                    "as_it_trains",
                    row["training_final_return"],
                    row["training_gap_closed"],
                    row["training_gap_closed_ci95"],
                ),
                (
                    f"last {row['late_evaluations']} evaluations",
                    "last_evaluations",
                    row["late_final_return"],
                    row["late_gap_closed"],
                    row["late_gap_closed_ci95"],
                ),
            ):
                if returns is None:
                    continue
                cell = " | ".join(
                    f"{returns[c]['mean']:.0f} ± {returns[c]['std']:.0f} (n={len(row['seeds'][c])})"
                    for c in ("partial_access", "partial_access_bc", "specified")
                )
                gains = " | ".join(
                    f"{point:.0f}" + ("" if np.isnan(low) else f" [{low:.0f}, {high:.0f}]")
                    for point, low, high in (
                        row["return_differences"][reading][k] for k in ("bc_minus_random", "full_minus_random")
                    )
                )
                ci = "" if np.isnan(ci95[0]) else f" [{ci95[0]:.0%}, {ci95[1]:.0%}]"
                verdict = row["verdict"] if label == "evaluation" else "(not the verdict)"
                lines.append(f"| {row['env_id']} | {row['method']} | {label} | {cell} | {gains} | {share:.0%}{ci} | {verdict} |")
    return "\n".join(lines) + "\n"


def plot_curves(ax, df, env_id: str, condition: str, method: str, column: str = "return_mean", **style: Any) -> bool:
    """Draw one group's evaluations on ``ax``: mean over seeds per timestep, +/- std shaded.

    :param ax: a matplotlib axis.
    :param df: a results table (:func:`collect_results`).
    :param env_id: the group's env, ``condition`` and ``method``.
    :param column: what to draw: ``return_mean`` (the evaluations, with the real human) or
        ``training_return_mean`` (the training episodes, with the human who acted).
    :param style: matplotlib line style; ``label`` gets the seed count appended.
    :return: whether the group has any value to draw.
    """
    sub = df[(df.env_id == env_id) & (df.condition == condition) & (df.method == method) & df[column].notna()]
    if sub.empty:
        return False
    grouped = sub.groupby("timestep")[column]
    mean, std, n = grouped.mean(), grouped.std(ddof=0).fillna(0), grouped.count()
    label = style.pop("label")
    ax.plot(mean.index, mean.to_numpy(), label=f"{label} (n={n.max()})", **style)
    ax.fill_between(mean.index, (mean - std).to_numpy(), (mean + std).to_numpy(), alpha=0.15, color=style.get("color"))
    return True


def _save(fig, path: Path) -> list[Path]:
    """Write ``fig`` as PNG and PDF, then close it (pyplot keeps every open figure alive)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    written = []
    for suffix in (".png", ".pdf"):
        fig.savefig(path.with_suffix(suffix), dpi=120)
        written.append(path.with_suffix(suffix))
    plt.close(fig)
    return written


def _band_lines(ax, band: dict[str, Any]) -> None:
    if "expert_ai" in band:
        ax.axhline(band["expert_ai"]["mean"], color="gray", ls="--", lw=0.8)
    ax.axhline(band["random_ai"]["mean"], color="gray", ls=":", lw=0.8)


def plot_figure4(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 4's layout: a row per env, a column per condition against specified."""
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
    spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path, curves: list[tuple[str, dict]], title: str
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


def plot_figure5(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 5's layout: a panel per env, the methods under Specified Orchestration.

    Not drawn for a grid with one curve there (one method, no reference): Figure 4 holds it.
    """
    curves = [(m, {"color": _METHOD_COLORS.get(m), "label": m}) for m in spec.methods]
    if _REFERENCE in spec.references:
        curves.append((_REFERENCE, {"color": "gray", "lw": 1, "label": "SAC, true reward"}))
    if "specified" not in spec.conditions or len(curves) < 2:
        return []
    return _specified_panels(spec, df, bands, path, curves, "Specified Orchestration")


def plot_references(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """A panel per env: the reference learners' curves (SB3 SAC and FastSAC), when the grid has both."""
    if not {"sac", "fastsac"} <= set(spec.references):
        return []
    curves = [
        ("sac", {"color": "gray", "label": "SB3 SAC"}),
        ("fastsac", {"color": "tab:purple", "ls": "--", "label": "FastSAC"}),
    ]
    return _specified_panels(spec, df, bands, path, curves, "true team reward")


def plot_aggregate(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """IQM and 95% CIs of the final normalised score per method and condition (rliable)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores = final_scores(df, bands)
    matrices = {f"{m}, {c}": mat for (m, c), per_env in sorted(scores.items()) if (mat := _matrix(per_env)) is not None}
    if not matrices:
        return []
    est = _iqm_ci(matrices)
    names = list(matrices)
    fig, ax = plt.subplots(figsize=(6, 0.45 * len(names) + 1.2))
    for i, name in enumerate(names):
        point, lo, hi = est[name]
        ax.plot([lo, hi], [i, i], color="tab:blue", lw=6, alpha=0.5, solid_capstyle="butt")
        ax.plot([point], [i], "k|", ms=14)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.axvline(1.0, color="gray", ls="--", lw=0.8)
    ax.axvline(0.0, color="gray", ls=":", lw=0.8)
    ax.set_xlabel("final normalised score: IQM and 95% bootstrap CI (0 random AI, 1 expert's AI half)")
    ax.set_title(f"{spec.name}: {', '.join(spec.envs)}", fontsize=9)
    return _save(fig, path)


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


def render_report(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], report_dir: str | Path) -> list[Path]:
    """Write ``results.csv``, the figures and ``claims.md`` from a results table; return the paths.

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
    claims.write_text(claims_markdown(spec, df, bands))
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


def write_report(spec: ExperimentSpec, out: str | Path, report_dir: str | Path | None = None) -> list[Path]:
    """The whole report of a grid's output folder; return the paths written.

    :param spec: the grid.
    :param out: its output folder (the cells' folders).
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
    if report_dir.resolve() == out.resolve():
        return render_report(spec, collect_results(spec, out), sanity_bands(spec, report_dir / "sanity_band.json"), report_dir)
    with tempfile.TemporaryDirectory(dir=report_dir) as snapshot:
        for cell in spec.cells():
            # result.json is written last: then these are final (a cell's policy exists once it finished)
            for name in ("result", "config", "evaluations", "policy", "reevaluations"):
                source = out / cell.key / CELL_FILES[name]
                if source.exists():
                    (Path(snapshot) / cell.key).mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, Path(snapshot) / cell.key / CELL_FILES[name])
        df = collect_results(spec, snapshot)
        written = render_report(spec, df, sanity_bands(spec, report_dir / "sanity_band.json"), report_dir)
        shutil.copytree(snapshot, report_dir / "cells", dirs_exist_ok=True)
    return written
