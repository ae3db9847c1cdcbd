"""``claims.md``: the report's text, the paper's claims and the comparisons beyond them, as measured.

:func:`claims_markdown` writes the grid's scale, the rules by which ``claims.md`` reads (the
reading, the statistics, the verdict rule, the two protocols), a summary table of both verdicts
of each claim (:func:`~sb3_teampref.experiments.claims.evaluate_claims`), the returns of every
group, the sanity bands, a table per claim of every comparison under both protocols and every
reading, and the comparisons beyond the paper
(:mod:`~sb3_teampref.experiments.comparisons`): FastSAC against SB3's SAC, the methods under
Specified Orchestration, and the share of the gap that a behaviour-cloned human closes.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_teampref.experiments.claim_set import ClaimSet
from sb3_teampref.experiments.claims import ClaimRow, evaluate_claims
from sb3_teampref.experiments.comparisons import BC_GAP_TARGET, bc_gap_closed, method_comparison, reference_agreement
from sb3_teampref.experiments.results import LATE_EVALUATIONS, PROTOCOLS, SANITY_BANDS, _final, _group, cell_readings
from sb3_teampref.experiments.spec import ExperimentSpec
from sb3_teampref.experiments.statistics import _P_TOLERANCE, ALPHA, CONFIDENCE, POOLED_IQM_MIN_RUNS, Effect

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["claims_markdown"]


def _design(effect: Effect) -> str:
    return {"Welch": "Welch t", "paired": "paired t", "one-sample": "one-sample t"}[effect.design]


def _p_text(effect: Effect) -> str:
    """The exact one-sided p of the claimed direction ("above"; "below" too where the CI lies
    below 0), and the smallest p these seeds allow where that is above ALPHA."""
    if not np.isfinite(effect.p_greater):
        return ""
    text = f"{effect.p_greater:.3f}"
    if effect.has_ci and effect.high < 0:
        text += f"; below: {effect.p_less:.3f}"
    if effect.min_p > ALPHA + _P_TOLERANCE:
        text += f" (min {effect.min_p:.3f})"
    return text


_PROTOCOL_LABELS = {"evaluation": "real human", "training": "as trained"}
_READING_LABELS = {
    "late": f"last {LATE_EVALUATIONS} (verdict)",
    "final": "final",
    "curve": "curve mean",
    "drop": "at the budget step (verdict)",
    "pooled": "pooled IQM (not the verdict)",
}


def _scale(spec: ExperimentSpec, df: pd.DataFrame) -> str:
    done = df[df.finished].groupby(["env_id", "condition", "method", "seed"]).ngroups if not df.empty else 0
    steps = ", ".join(f"{e} {n:,}" for e, n in spec.n_timesteps.items())
    return (
        f"Grid `{spec.name}`: {done} of {len(spec.cells())} cells finished; envs and steps: {steps}; "
        f"methods {spec.methods}; conditions {list(spec.conditions)}; seeds {spec.seeds}; profile `{Path(spec.profile).name}`"
        + (f"; params {spec.params}" if spec.params else "")
        + f"; {spec.eval_episodes} evaluation episodes with the real human and full access."
    )


def _rules() -> list[str]:
    """How ``claims.md`` reads: the reading, the statistics, the verdict rule, the protocols."""
    return [
        "**Reading, fixed before the cells ran.** Every verdict reads each finished cell's mean over its last "
        f"{LATE_EVALUATIONS} evaluations. Beside it, deciding nothing: the final evaluation, and the area under "
        "the curve (the mean over all of a cell's evaluations, which are evenly spaced). Claim 3's drop reads the "
        "last evaluation at or before the budget step minus the next one.",
        "",
        "**Statistics.** Scores are normalised per env: 0 = random AI agent with the default human, 1 = the "
        "expert's own AI half (or the SAC reference where there is no expert). An effect is a difference of means "
        f"over seeds. Its {CONFIDENCE:.0%} CI is a Welch t-interval for independent runs, and a paired t-interval "
        "for runs paired by common random numbers: the same seed of two conditions that differ only after the "
        "access budget (specified, partial_access, partial_access_bc), whose evaluations up to the budget step are "
        "equal to the last digit, so that they are one run until then (checked on the data, not assumed). Claim 5 "
        "and claim 3's drop are one-sample t-intervals. p is the exact one-sided permutation p-value over seeds in "
        "the claimed direction (every relabelling of the runs between the two groups, or every sign flip within a "
        "pair; scipy.stats.permutation_test). The t-interval covers close to 95% at these seed counts for normal "
        "data; the percentile bootstrap used before covered about 75-80% at 3 against 3 (a test simulates both). "
        "A mean of 3 runs is called a mean: rliable's IQM, with a stratified bootstrap, appears only where a group "
        f"pools at least {POOLED_IQM_MIN_RUNS} runs over two or more envs, and decides nothing.",
        "",
        f"**Verdict.** *holds* when the CI lies above 0 in the claimed direction and p <= {ALPHA}; *does not hold* "
        f"when the CI lies below 0 and the p of that direction is <= {ALPHA}; *inconclusive* otherwise. The "
        "smallest exact p that n seeds allow is 1/C(n1+n2, n1) for independent groups (3 against 3: 0.050; 2 "
        "against 3: 0.100) and 1/2^n paired or one-sample (3 seeds: 0.125). Where it is above "
        f"{ALPHA}, no exact test can decide, the CI alone does, and the verdict is marked † (it rests on the "
        "t-interval's normal model); the p column gives that smallest p as (min ...).",
        "",
        "**Two protocols, two verdicts.** *With the real human* (this package's): the evaluations, in which the "
        "AI agent acts deterministically with the oracle human and full access, in every condition. *As the team "
        "trained* (the paper's curves, its episodic returns): the training episodes' true return since the "
        "previous evaluation (`training_return_mean`), with the human who acted (random actions once a partial "
        "budget is spent) and SAC's sampled actions; cells from before that record say *not recorded*.",
    ]


def _band_text(env_id: str, band: dict[str, Any]) -> str:
    parts = [f"{k} {band[k]['mean']:.0f} ± {band[k]['std']:.0f}" for k in ("random_ai", "expert_ai") if k in band]
    where = band.get("computed_on") or {}
    if band.get("source") == "package":
        origin = f"the package's band (`sb3_teampref/experiments/{SANITY_BANDS.name}`, every report's)"
        if band.get("taken_from"):
            origin += f", first shipped in `{band['taken_from']}`"
        if where.get("committed_in"):
            origin += f" at {str(where['committed_in'])[:7]}"
        parts.append(origin)
    if where.get("cpu"):
        parts.append(f"computed on {where['cpu']} ({where['cpu_capability']}) at {str(where['git_commit'])[:7]}")
    elif where:
        parts.append("CPU not recorded")
    return f"Sanity band, {env_id}: {'; '.join(parts)}."


def _measured(verdict: str, scope: str) -> str:
    """The scope of a verdict that measured something (none for "not recorded", "not measured")."""
    return "" if verdict.startswith("not ") else scope


def _verdict_text(verdict: str, ci_only: bool, scope: str = "") -> str:
    return f"**{verdict}**" + ("†" if ci_only else "") + (f" ({scope})" if scope else "")


def _row_verdict(row: ClaimRow) -> str:
    if row.effect is None:
        return row.verdict if row.text == "" else "(not the verdict)"
    if row.decides:
        return _verdict_text(row.verdict, row.ci_only)
    return f"*alone: {row.verdict}*"


def _ci(low: float, high: float, fmt: str = "{:.0f}") -> str:
    if np.isnan(low) or np.isnan(high):
        return ""
    if np.isinf(low) or np.isinf(high):
        return " [unbounded]"
    return f" [{fmt.format(low)}, {fmt.format(high)}]"


def _direction_p(entry: dict[str, Any]) -> str:
    """The exact one-sided p in the direction of a difference (its smallest possible beside it)."""
    p = entry["p_greater"] if entry["difference"] >= 0 else entry["p_less"]
    if not np.isfinite(p):
        return ""
    return f"{p:.3f}" + (f" (min {entry['min_p']:.3f})" if entry["min_p"] > ALPHA + _P_TOLERANCE else "")


def _readings_beside(entry: dict[str, Any]) -> str:
    """``final ... ; curve ...`` of a difference entry (:func:`_difference_entry`)."""
    return " | ".join(f"{entry['readings'][r]['effect']:.0f}" + _ci(*entry["readings"][r]["ci95"]) for r in ("final", "curve"))


def claims_markdown(
    spec: ExperimentSpec,
    df: pd.DataFrame,
    bands: dict[str, dict[str, Any]],
    claims: ClaimSet | str | Path | None = None,
) -> str:
    """``claims.md``: the rules, a summary table of both verdicts, the returns, then each claim.

    :param spec: the grid.
    :param df: its results table (:func:`~sb3_teampref.experiments.results.collect_results`).
    :param bands: the team sanity band per env (:func:`~sb3_teampref.experiments.results.sanity_bands`).
    :param claims: the claims (:func:`~sb3_teampref.experiments.claim_set.load_claims`'s, or a claims
        file); default the paper's.
    """
    measured = evaluate_claims(spec, df, bands, claims)
    lines = [f"# Claims of the paper, measured: `{spec.name}`", "", _scale(spec, df), ""]
    lines += _rules()
    lines += [
        "",
        f"| # | claim | {PROTOCOLS['evaluation'][1]} (evaluation) | {PROTOCOLS['training'][1]} (the paper's curves) |",
        "|---|---|---|---|",
    ]
    for c in measured:
        cells = [_verdict_text(v, c.ci_only.get(p, False), _measured(v, c.scope)) for p, v in c.verdicts().items()]
        lines.append(f"| {c.number} | {c.text} | {cells[0]} | {cells[1]} |")
    lines += [
        "",
        "## Returns",
        "",
        f"Per group, over seeds (mean ± std): the final evaluation, the mean of each cell's last {LATE_EVALUATIONS} "
        "evaluations (the verdicts' reading), the mean over the curve, and the same last evaluations' training "
        "episodes (as the team trained; empty where the cells did not record them).",
        "",
        f"| env | condition | method | seeds | final return (mean ± std) | last {LATE_EVALUATIONS} evaluations | "
        f"mean over the curve | as trained, last {LATE_EVALUATIONS} | labels |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    final = _final(df)
    readings, training = cell_readings(df), cell_readings(df, "training_return_mean")

    def spread(frame, column: str) -> str:
        values = frame[column].dropna()
        return "" if values.empty or len(values) < len(frame) else f"{values.mean():.0f} ± {values.std(ddof=0):.0f}"

    for (env_id, condition, method), g in final.groupby(["env_id", "condition", "method"], sort=False):
        labels = "" if g.labels.isna().all() else f"{g.labels.mean():.0f}"
        returns = f"{g.return_mean.mean():.0f} ± {g.return_mean.std(ddof=0):.0f}"
        r, t = (_group(x, env_id, condition, method) for x in (readings, training))
        lines.append(
            f"| {env_id} | {condition} | {method} | {len(g)} | {returns} | {spread(r, 'late')} | {spread(r, 'curve')} | "
            f"{spread(t, 'late')} | {labels} |"
        )
    for env_id in spec.envs:
        lines.append("\n" + _band_text(env_id, bands.get(env_id, {})))
    for c in measured:
        title = "; ".join(
            f"{PROTOCOLS[p][1]}: {v}"
            + ("†" if c.ci_only.get(p) else "")
            + (f" ({_measured(v, c.scope)})" if _measured(v, c.scope) else "")
            for p, v in c.verdicts().items()
        )
        lines += ["", f"## Claim {c.number}: {title}", "", c.text, ""]
        if c.rows:
            lines += [
                "| comparison | protocol | reading | groups: mean (n) | effect [95% CI] | CI | exact p (one-sided) | verdict |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for row in c.rows:
                e = row.effect
                lines.append(
                    f"| {row.comparison} | {_PROTOCOL_LABELS[row.protocol]} | {_READING_LABELS[row.reading]} | "
                    f"{row.groups()} | {row.measured()} | {'' if e is None else _design(e)} | "
                    f"{'' if e is None else _p_text(e)} | {_row_verdict(row)} |"
                )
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
            f"Difference: fastsac - sac of the means of each cell's last {LATE_EVALUATIONS} evaluations (the verdict), "
            "with a Welch 95% CI and the exact one-sided permutation p in its direction; the final evaluation and the "
            "mean over the curve beside it. Verdict: one is higher by the rule above, else they agree within seed "
            "noise.",
            "",
            "| env | SB3 SAC per seed | FastSAC per seed | SB3 SAC final | FastSAC final | difference, "
            f"last {LATE_EVALUATIONS} [95% CI] | p | final | curve mean | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in agreement:
            per_seed = [", ".join(f"{v:.0f}" for v in row["final_return"][m].values()) for m in ("sac", "fastsac")]
            means = [f"{row['mean'][m]:.0f} ± {row['std'][m]:.0f}" for m in ("sac", "fastsac")]
            lines.append(
                f"| {row['env_id']} | {per_seed[0]} | {per_seed[1]} | {means[0]} | {means[1]} | "
                f"{row['difference']:.0f}{_ci(*row['difference_ci95'])} | {_direction_p(row)} | {_readings_beside(row)} | "
                f"{_verdict_text(row['verdict'], row['ci_only'])} |"
            )
    methods = method_comparison(spec, df)
    if methods:
        lines += [
            "",
            "## The methods under Specified Orchestration",
            "",
            f"Difference: method - {spec.methods[0]} of the means of each cell's last {LATE_EVALUATIONS} evaluations "
            "(the verdict), with a Welch 95% CI (the runs of two methods are independent) and the exact one-sided "
            "permutation p in its direction; the final evaluation and the mean over the curve (every evaluation, "
            "averaged per seed, then over seeds) beside it. Minutes: a cell's wall time (training and evaluations).",
            "",
            f"| env | method | final return per seed | final (mean ± std) | last {LATE_EVALUATIONS} (mean) | mean over "
            f"the curve | minutes per cell | difference, last {LATE_EVALUATIONS} [95% CI] | p | final | curve mean | "
            "verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in methods:
            per_seed = ", ".join(f"{v:.0f}" for v in row["final_return"].values())
            if row["difference"] is None:
                difference, p, beside, verdict = "", "", " | ", ""
            else:
                difference = f"{row['difference']:.0f}{_ci(*row['difference_ci95'])}"
                p, beside, verdict = _direction_p(row), _readings_beside(row), _verdict_text(row["verdict"], row["ci_only"])
            lines.append(
                f"| {row['env_id']} | {row['method']} | {per_seed} | {row['mean']:.0f} ± {row['std']:.0f} | "
                f"{row['late_mean']:.0f} | {row['curve_mean']:.0f} | {row['wall_seconds'] / 60:.0f} | {difference} | "
                f"{p} | {beside} | {verdict} |"
            )
    gap = bc_gap_closed(spec, df)
    if gap:
        lines += [
            "",
            "## Beyond the paper: a behaviour-cloned human after the budget",
            "",
            "The share of the gap between random human actions after the access budget (`partial_access`, the "
            "paper) and full access (`specified`) that the cloned human closes (`partial_access_bc`): "
            "(bc - random) / (full - random) of the mean returns, with Fieller's 95% CI (Welch-Satterthwaite, with "
            "the covariance of runs paired by common random numbers where the data shows them paired). Target: at "
            f"least {BC_GAP_TARGET:.0%}. The verdict reads each cell's mean over its last {LATE_EVALUATIONS} "
            "evaluations with the real human; the final evaluation and the curve mean are beside it, and the same "
            "readings of the training episodes (*as trained*: with the human who acted, after the budget random "
            "actions or the cloned human) give the second verdict.",
            "",
            "A share is a ratio: it means nothing where the gap itself, full - random, does not stand apart from 0. "
            "So the returns gained over random actions are given too, each with its CI (Welch, or paired where the "
            "runs are) and exact one-sided p; where full - random does not hold above 0 by the rule above, the "
            "verdict is inconclusive (no gap), whatever the share's CI says. Fieller's CI is unbounded there.",
            "",
        ]
        for row in gap:
            pairs = ", ".join(f"{k}: {'paired' if v else 'independent'}" for k, v in row["paired"].items())
            lines += [f"{row['env_id']}, {row['method']}: runs {pairs} (from the evaluations up to the budget step).", ""]
        lines += [
            "| env | method | protocol | reading | random after budget | cloned human after budget | full access "
            "| cloned - random [95% CI], p | full - random [95% CI], p | gap closed [95% CI] | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in gap:
            for protocol, entries in row["readings"].items():
                for reading, entry in entries.items():
                    if entry is None:
                        if reading == "late":
                            lines.append(
                                f"| {row['env_id']} | {row['method']} | {_PROTOCOL_LABELS[protocol]} | "
                                f"{_READING_LABELS[reading]} | | | | | | | not recorded |"
                            )
                        continue
                    cells = " | ".join(
                        f"{entry['returns'][c]['mean']:.0f} ± {entry['returns'][c]['std']:.0f} (n={entry['returns'][c]['n']})"
                        for c in ("partial_access", "partial_access_bc", "specified")
                    )
                    gains = " | ".join(
                        f"{d['effect']:.0f}{_ci(*d['ci95'])}"
                        + (f", p {d['p_greater']:.3f}" if np.isfinite(d["p_greater"]) else "")
                        + (" (paired)" if d["design"] == "paired" else "")
                        + (f" (min p {d['min_p']:.3f})" if d["min_p"] > ALPHA + _P_TOLERANCE else "")
                        for d in (entry["differences"][k] for k in ("bc_minus_random", "full_minus_random"))
                    )
                    share = f"{entry['gap_closed']:.0%}{_ci(*entry['gap_closed_ci95'], fmt='{:.0%}')}"
                    verdict = f"**{entry['verdict']}**" if reading == "late" else f"*alone: {entry['verdict']}*"
                    lines.append(
                        f"| {row['env_id']} | {row['method']} | {_PROTOCOL_LABELS[protocol]} | {_READING_LABELS[reading]} "
                        f"| {cells} | {gains} | {share} | {verdict} |"
                    )
    return "\n".join(lines) + "\n"
