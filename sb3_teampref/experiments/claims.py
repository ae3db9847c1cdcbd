"""The paper's claims, read from data and measured on a grid's finished cells.

The claims (their text, the conditions, methods and envs each compares, its thresholds) are data:
``claims.yml`` (:data:`~sb3_teampref.experiments.claim_set.CLAIMS_FILE`, package data) or the
file a grid spec names (its ``claims:`` key), read and checked whole by
:func:`~sb3_teampref.experiments.claim_set.load_claims` (its module,
:mod:`~sb3_teampref.experiments.claim_set`, measures nothing; this one also gives its names).
How a claim is measured is code: :func:`evaluate_claims` makes each of its comparisons
(:class:`~sb3_teampref.experiments.claim_set.Comparison`) per method and env on normalised scores
(:func:`~sb3_teampref.experiments.results.normalised_readings`), under both protocols
(:data:`~sb3_teampref.experiments.results.PROTOCOLS`) and every reading
(:data:`~sb3_teampref.experiments.results.READINGS`), one :class:`ClaimRow` each; the verdicts
read each cell's mean over its last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS`
evaluations (a drop: the last evaluation at or before the budget step minus the next one), by
:func:`~sb3_teampref.experiments.statistics.decide`, combined over comparisons into a
:class:`Claim` (*holds* when every one holds, *does not hold* when one does not).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

# The claims file's names are also read from here (the redundant aliases re-export them); the API
# reference documents them once, in claim_set, so they stay out of __all__.
from sb3_teampref.experiments.claim_set import CLAIMS_FILE as CLAIMS_FILE
from sb3_teampref.experiments.claim_set import ClaimDefinition as ClaimDefinition
from sb3_teampref.experiments.claim_set import ClaimSet as ClaimSet
from sb3_teampref.experiments.claim_set import ClaimsFileError as ClaimsFileError
from sb3_teampref.experiments.claim_set import Comparison as Comparison
from sb3_teampref.experiments.claim_set import load_claims as load_claims
from sb3_teampref.experiments.results import (
    PROTOCOLS,
    READINGS,
    _group,
    _score_range,
    _scores_by_group,
    normalised_readings,
    runs_are_paired,
)
from sb3_teampref.experiments.spec import Cell, ExperimentSpec
from sb3_teampref.experiments.statistics import (
    Effect,
    _iqm_ci,
    _matrix,
    _pools_enough,
    compare_runs,
    decide,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["NEAR_OPTIMAL", "Claim", "ClaimRow", "evaluate_claims"]

#: The readings that decide a claim's verdict: the late reading, and a drop at the budget step.
_VERDICT_READINGS = ("late", "drop")


# ---------------------------------------------------------------------- the claims, measured
@dataclass
class ClaimRow:
    """One comparison of a claim, under one protocol and one reading.

    ``effect`` is ``None`` where the cells did not record what the protocol reads ("not
    recorded"), or for an information row (``text``: a pooled IQM). ``ci_only``: the verdict
    rests on the CI alone (the seeds allow no exact p at or below
    :data:`~sb3_teampref.experiments.statistics.ALPHA`).
    """

    comparison: str
    protocol: str
    reading: str
    effect: Effect | None
    verdict: str
    ci_only: bool = False
    text: str = ""

    @property
    def decides(self) -> bool:
        """Whether the row's reading decides the claim's verdict."""
        return self.reading in _VERDICT_READINGS

    def measured(self) -> str:
        """The effect and its CI, as ``claims.md`` writes it."""
        if self.text:
            return self.text
        e = self.effect
        if e is None:
            return "not recorded"
        name = "drop " if self.reading == "drop" else ""
        if e.design == "one-sample":
            point, low, high = e.effect + e.offset, e.low + e.offset, e.high + e.offset
            ci = "(one seed: no CI)" if not e.has_ci else f"[{low:.2f}, {high:.2f}]"
            versus = f" vs {e.offset:g}" if e.offset else ""
            return f"{name}{point:.2f} {ci}{versus}"
        ci = "(one seed: no CI)" if not e.has_ci else f"[{e.low:+.2f}, {e.high:+.2f}]"
        return f"{e.effect:+.2f} {ci}"

    def groups(self) -> str:
        """The groups' means and run counts, as ``claims.md`` writes them."""
        e = self.effect
        if e is None:
            return ""
        return " vs ".join(f"{m:.2f} (n={n})" for m, n in zip(e.means, e.n, strict=True))


@dataclass
class Claim:
    """One claim of the paper, as measured.

    ``verdict``: with the real human (the evaluations, this package's protocol);
    ``training_verdict``: as the team trained (the training episodes, the paper's curves); each
    on the verdict's reading (:data:`~sb3_teampref.experiments.results.READINGS`). ``scope``
    names the methods measured where the claim is about all three and fewer ran ("PEBBLE
    only"). ``ci_only``: per protocol, whether the verdict rests on a CI alone
    (:func:`~sb3_teampref.experiments.statistics.decide`).
    """

    number: int
    text: str
    verdict: str
    rows: list[ClaimRow]
    note: str = ""
    training_verdict: str = "not measured"
    scope: str = ""
    ci_only: dict[str, bool] = field(default_factory=dict)

    def verdicts(self) -> dict[str, str]:
        """The verdict per protocol (:data:`~sb3_teampref.experiments.results.PROTOCOLS`)."""
        return {"evaluation": self.verdict, "training": self.training_verdict}


def _combine(verdicts: Sequence[str]) -> str:
    if not verdicts:
        return "not measured"
    if all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "does not hold" for v in verdicts):
        return "does not hold"
    return "inconclusive"


def _protocol_verdict(rows: Sequence[ClaimRow], protocol: str) -> tuple[str, bool]:
    """A claim's verdict under one protocol: every deciding comparison's, combined."""
    deciding = [r for r in rows if r.protocol == protocol and r.decides]
    if not deciding:
        return ("not measured" if protocol == "evaluation" else "not recorded"), False
    recorded = [r for r in deciding if r.effect is not None]
    if not recorded:
        return "not recorded", False
    verdict = _combine([r.verdict for r in recorded])
    ci_only = verdict in ("holds", "does not hold") and any(r.ci_only for r in recorded if r.verdict == verdict)
    if len(recorded) < len(deciding):
        verdict += " (where recorded)"
    return verdict, ci_only


def _effect_of(ga: pd.DataFrame, gb: pd.DataFrame, reading: str, paired: bool) -> Effect | None:
    """``a - b`` of one reading, or ``None`` where a run lacks it."""
    if paired:
        both = ga.merge(gb, on="seed", suffixes=("_a", "_b"))
        a, b = both[f"{reading}_a"], both[f"{reading}_b"]
    else:
        a, b = ga[reading], gb[reading]
    if a.empty or b.empty or a.isna().any() or b.isna().any():
        return None
    return compare_runs(a.to_numpy(dtype=float), b.to_numpy(dtype=float), paired=paired)


def _comparison_rows(
    spec: ExperimentSpec,
    df: pd.DataFrame,
    scores: dict[str, Any],
    env_id: str,
    a: tuple[str, str],
    b: tuple[str, str],
    comparison: str,
) -> list[ClaimRow]:
    """``a - b`` (each ``(condition, method)``) claimed above 0, under both protocols, every reading."""
    paired = a[1] == b[1] and runs_are_paired(spec, df, env_id, a[1], a[0], b[0])
    rows: list[ClaimRow] = []
    for protocol, frame in scores.items():
        ga, gb = _group(frame, env_id, *a), _group(frame, env_id, *b)
        if ga.empty or gb.empty:
            continue
        effects = {r: _effect_of(ga, gb, r, paired) for r in READINGS}
        if effects["late"] is None:
            rows.append(ClaimRow(comparison, protocol, "late", None, "not recorded"))
            continue
        for reading, effect in effects.items():
            if effect is not None:
                verdict, ci_only = decide(effect)
                rows.append(ClaimRow(comparison, protocol, reading, effect, verdict, ci_only))
    return rows


def _one_sample_rows(
    scores: dict[str, Any], env_id: str, group: tuple[str, str], threshold: float, comparison: str
) -> list[ClaimRow]:
    """``mean(group) >= threshold`` under both protocols, every reading."""
    rows: list[ClaimRow] = []
    for protocol, frame in scores.items():
        g = _group(frame, env_id, *group)
        if g.empty:
            continue
        if g.late.isna().any():
            rows.append(ClaimRow(comparison, protocol, "late", None, "not recorded"))
            continue
        for reading in READINGS:
            if g[reading].isna().any():
                continue
            effect = compare_runs(g[reading].to_numpy(dtype=float), offset=threshold)
            verdict, ci_only = decide(effect)
            rows.append(ClaimRow(comparison, protocol, reading, effect, verdict, ci_only))
    return rows


def _pooled_row(
    scores: dict[str, Any], groups: dict[str, tuple[str, str]], envs: Sequence[str], comparison: str
) -> ClaimRow | None:
    """rliable's IQM of each group pooled over ``envs`` (evaluation, late reading), where each
    pools at least :data:`~sb3_teampref.experiments.statistics.POOLED_IQM_MIN_RUNS` runs over two
    or more envs; else ``None``."""
    if len(envs) < 2:
        return None
    per_group = _scores_by_group(scores["evaluation"], "late")
    matrices = {name: _matrix(per_group.get((m, c), {}), envs) for name, (c, m) in groups.items()}
    if not all(_pools_enough(x) and x.shape[1] == len(envs) for x in matrices.values()):
        return None
    est = _iqm_ci(matrices)
    text = " vs ".join(
        f"{name} IQM {p:.2f} [{lo:.2f}, {hi:.2f}] ({matrices[name].size} runs)" for name, (p, lo, hi) in est.items()
    )
    return ClaimRow(comparison, "evaluation", "pooled", None, "(not the verdict)", text=text)


def _drop_rows(cell_df: pd.DataFrame, end: int, span: tuple[float, float], comparison: str) -> list[ClaimRow]:
    """Per seed, the reading at the last evaluation at or before step ``end`` minus the next one,
    normalised by ``span``: one-sample, under both protocols."""
    rows = []
    for protocol, (column, _) in PROTOCOLS.items():
        drops = []
        for _, seed_df in cell_df.groupby("seed"):
            before = seed_df[seed_df.timestep <= end].sort_values("timestep")
            after = seed_df[seed_df.timestep > end].sort_values("timestep")
            if before.empty or after.empty:
                continue
            first_after, last_before = (
                float(np.nan if x is None else x) for x in (after[column].iloc[0], before[column].iloc[-1])
            )
            drops.append((last_before - first_after) / (span[1] - span[0]))
        if not drops:
            continue
        if np.isnan(drops).any():
            rows.append(ClaimRow(comparison, protocol, "drop", None, "not recorded"))
            continue
        effect = compare_runs(np.array(drops, dtype=float))
        verdict, ci_only = decide(effect)
        rows.append(ClaimRow(comparison, protocol, "drop", effect, verdict, ci_only))
    return rows


def _scope(rows: Sequence[ClaimRow], paper_methods: Sequence[str]) -> str:
    """ "PEBBLE only" where a claim about all the paper's methods measured fewer."""
    measured = sorted({r.comparison.split(":", 1)[0].split(" ", 1)[0] for r in rows if r.effect is not None})
    measured = [m for m in paper_methods if m in measured]
    if not measured or len(measured) == len(paper_methods):
        return ""
    return " and ".join(m.upper() for m in measured) + " only"


def _claim(definition: ClaimDefinition, rows: list[ClaimRow], paper_methods: Sequence[str]) -> Claim:
    """A claim's verdicts from its rows, and the note where the two protocols disagree."""
    note = definition.note
    (verdict, ci_eval), (training, ci_train) = (_protocol_verdict(rows, p) for p in PROTOCOLS)
    if verdict == "not measured":
        training = "not measured"
    scope = _scope(rows, paper_methods) if definition.scoped and verdict != "not measured" else ""
    disagree = [v.split(" (")[0] for v in (verdict, training)]
    if set(disagree) <= {"holds", "does not hold", "inconclusive"} and disagree[0] != disagree[1]:
        deciding = [r for r in rows if r.decides and r.effect is not None]
        detail = "; ".join(f"{PROTOCOLS[r.protocol][1]}, {r.comparison}: {r.measured()}: {r.verdict}" for r in deciding)
        note = (
            f"The two protocols disagree ({PROTOCOLS['evaluation'][1]}: {disagree[0]}; "
            f"{PROTOCOLS['training'][1]}: {disagree[1]}): {detail}. The team as it trained meets random human "
            "actions once a partial budget is spent, and acts with SAC's sampled actions; the evaluation meets the "
            "real human with full access, acting deterministically (docs/guide/deviations.md)." + (f" {note}" if note else "")
        )
    return Claim(
        definition.number, definition.text, verdict, rows, note, training, scope, {"evaluation": ci_eval, "training": ci_train}
    )


def _has(spec: ExperimentSpec, requires: Mapping[str, Sequence[str]]) -> bool:
    """Whether the grid has every condition and method of ``requires``."""
    return set(requires.get("conditions", ())) <= set(spec.conditions) and set(requires.get("methods", ())) <= set(spec.methods)


@dataclass(frozen=True)
class _Grid:
    """What a claim's comparisons read: the grid, its results, its sanity bands, and its
    normalised readings per protocol (:func:`~sb3_teampref.experiments.results.normalised_readings`)."""

    spec: ExperimentSpec
    df: pd.DataFrame
    bands: dict[str, dict[str, Any]]
    scores: dict[str, pd.DataFrame]


def _per_method_rows(comparison: Comparison, grid: _Grid, method: str, env_id: str) -> list[ClaimRow]:
    """The rows of a per-method comparison (:attr:`Comparison.per_method`) for one method and env."""
    spec, df, scores = grid.spec, grid.df, grid.scores
    if comparison.kind == "conditions":
        a, b = comparison.groups
        return _comparison_rows(spec, df, scores, env_id, (a, method), (b, method), f"{method} on {env_id}: {a} - {b}")
    if comparison.kind == "at_least":
        label = f"{method} on {env_id}: normalised score >= {comparison.threshold}"
        return _one_sample_rows(scores, env_id, (comparison.condition, method), comparison.threshold, label)
    (condition,) = comparison.groups
    cell_df = df[(df.env_id == env_id) & (df.method == method) & (df.condition == condition) & df.finished]
    span = _score_range(df, env_id, grid.bands[env_id])
    if cell_df.empty or span is None:
        return []
    budget = spec.env_kwargs(Cell(env_id, condition, method, 0)).get("access_budget", 1.0)
    end = round(budget * spec.n_timesteps[env_id])
    label = f"{method} on {env_id}: last evaluation with access (step <= {end}) - the next"
    return _drop_rows(cell_df, end, span, label)


def _measure(definition: ClaimDefinition, grid: _Grid, paper_methods: Sequence[str]) -> Claim:
    """One claim against the grid: its comparisons' rows, then its verdicts."""
    spec, df, scores = grid.spec, grid.df, grid.scores
    rows: list[ClaimRow] = []
    if _has(spec, definition.requires):
        envs = [e for e in definition.envs if e in spec.envs] if definition.envs else list(spec.envs)
        comparisons = [c for c in definition.comparisons if _has(spec, c.requires)]
        per_method = [c for c in comparisons if c.per_method]
        for method in spec.methods if per_method else ():
            for env_id in envs:
                for comparison in per_method:
                    rows += _per_method_rows(comparison, grid, method, env_id)
            for comparison in per_method:
                if comparison.pooled:
                    a, b = comparison.groups
                    pooled = _pooled_row(scores, {a: (a, method), b: (b, method)}, envs, f"{method}, pooled over envs")
                    rows += [pooled] if pooled else []
        for comparison in comparisons:
            if comparison.per_method or not set(comparison.groups) <= set(spec.methods):
                continue
            (a, b), condition = comparison.groups, comparison.condition
            for env_id in envs:
                rows += _comparison_rows(spec, df, scores, env_id, (condition, a), (condition, b), f"{a} - {b} on {env_id}")
            if comparison.pooled:
                pooled = _pooled_row(scores, {a: (condition, a), b: (condition, b)}, envs, f"{a} vs {b}, pooled")
                rows += [pooled] if pooled else []
    return _claim(definition, rows, paper_methods)


def evaluate_claims(
    spec: ExperimentSpec,
    df: pd.DataFrame,
    bands: dict[str, dict[str, Any]],
    claims: ClaimSet | str | Path | None = None,
) -> list[Claim]:
    """The paper's claims (sections 6.3, 6.4;
    :data:`~sb3_teampref.experiments.claim_set.CLAIMS_FILE`) against the finished cells of the grid.

    Each comparison is made per method and env on normalised scores, under both protocols
    (:data:`~sb3_teampref.experiments.results.PROTOCOLS`) and every reading
    (:data:`~sb3_teampref.experiments.results.READINGS`); the verdicts read each cell's mean
    over its last :data:`~sb3_teampref.experiments.results.LATE_EVALUATIONS` evaluations (a
    drop: the last evaluation at or before the budget step minus the next one), by
    :func:`~sb3_teampref.experiments.statistics.decide`, combined over comparisons (*holds* when
    every one holds, *does not hold* when one does not).

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param claims: the claims (:func:`~sb3_teampref.experiments.claim_set.load_claims`'s, or a
        claims file); default the paper's.
    :return: one :class:`Claim` per claim, in the file's order.
    """
    claim_set = claims if isinstance(claims, ClaimSet) else load_claims(claims)
    scores = {protocol: normalised_readings(df, bands, column) for protocol, (column, _) in PROTOCOLS.items()}
    grid = _Grid(spec, df, bands, scores)
    return [_measure(d, grid, claim_set.paper_methods) for d in claim_set.claims]


#: The paper's near-optimal threshold of the normalised score (its ``at_least`` comparison).
NEAR_OPTIMAL: float = next(c.threshold for d in load_claims().claims for c in d.comparisons if c.kind == "at_least")
