"""Learning curves of a grid's cells, from its shipped ``results.csv``: the README's figure.

Reads ``benchmarks/results/experiments/<grid>/results.csv`` (written by ``sb3-teampref
experiment report``) with the package's readers (:func:`~sb3_teampref.experiments.results.load_results`,
:func:`~sb3_teampref.experiments.results.cell_readings`, the team sanity band of
:func:`~sb3_teampref.experiments.results.shipped_sanity_bands`) and draws, for each
``condition/method`` asked, the true team return with the real human over the finished cells'
seeds (mean, and a band of one standard deviation), with the random AI agent's and the expert's
AI half's returns; a second panel shows the success rate where the env reports one. No training:
the cells are the grid's (``sb3-teampref experiment run GRID``).

Usage::

    python benchmarks/learning_curves.py                      # figure4_cheetah_cpu: PEBBLE vs SAC
    python benchmarks/learning_curves.py methods_cheetah_cpu --curves specified/pebble specified/rune specified/surf

Writes ``benchmarks/results/<name>.png`` and ``.json`` (``--name``; default
``learning_curves_<grid>``). The JSON holds, per curve, each seed's final evaluation and its
``late`` reading (the mean of its last evaluations, the verdicts' reading), and, against the
last curve, the ratio of final returns and of gains over the random AI agent.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results"
GRIDS = RESULTS / "experiments"
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
#: How each method is named in the legend.
NAMES = {
    "pebble": "TeamPbrlSAC, PEBBLE (preferences)",
    "surf": "TeamPbrlSAC, SURF (preferences)",
    "rune": "TeamPbrlSAC, RUNE (preferences)",
    "sac": "SAC (true reward)",
    "fastsac": "FastSAC (true reward)",
}

__all__ = ["curves", "main"]


def curves(grid: str, curve_keys: list[str], env_id: str | None = None) -> tuple[dict[str, Any], Any]:
    """The curves' numbers and the figure.

    :param grid: a folder name under ``benchmarks/results/experiments/``.
    :param curve_keys: ``condition/method`` of each curve; the last one is the reference of the
        ratios.
    :param env_id: the env (default: the grid's only one).
    :return: ``(record, figure)``.
    :raises SystemExit: naming the grid, env or curve that has no finished cell.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    from sb3_teampref.experiments.results import LATE_EVALUATIONS, cell_readings, load_results, shipped_sanity_bands

    path = GRIDS / grid / "results.csv"
    if not path.exists():
        raise SystemExit(f"no {path}: give a grid with a shipped report, one of {sorted(p.name for p in GRIDS.iterdir())}")
    df = load_results(path)
    df = df[df.finished]
    envs = sorted(df.env_id.unique())
    env_id = env_id or (envs[0] if len(envs) == 1 else None)
    if env_id not in envs:
        raise SystemExit(f"--env {env_id!r}: {grid} has finished cells on {envs}")
    df = df[df.env_id == env_id]
    band = shipped_sanity_bands().get(env_id)
    readings = cell_readings(df)
    with_success = df.success_rate.notna().any()
    fig, axes = plt.subplots(1, 2 if with_success else 1, figsize=(12 if with_success else 7, 4), squeeze=False)
    record: dict[str, Any] = {
        "grid": grid,
        "results": str(path.relative_to(RESULTS.parent.parent)),
        "env": env_id,
        "late_evaluations": LATE_EVALUATIONS,
        "curves": {},
    }
    for i, key in enumerate(curve_keys):
        color = COLORS[i % len(COLORS)]
        condition, _, method = key.partition("/")
        rows = df[(df.condition == condition) & (df.method == method)]
        if rows.empty:
            raise SystemExit(
                f"--curves {key}: {grid} has no finished {env_id} cell of condition {condition!r}, method {method!r}"
            )
        seeds = sorted(int(s) for s in rows.seed.unique())
        steps = sorted(set.intersection(*(set(rows[rows.seed == s].timestep) for s in seeds)))
        table = rows[rows.timestep.isin(steps)].pivot_table(index="seed", columns="timestep", values="return_mean")
        y = table.to_numpy(dtype=float)
        label = f"{NAMES.get(method, method)}, {len(seeds)} seeds"
        axes[0, 0].plot(steps, y.mean(0), color=color, label=label)
        axes[0, 0].fill_between(steps, y.mean(0) - y.std(0), y.mean(0) + y.std(0), color=color, alpha=0.2)
        late = readings[(readings.condition == condition) & (readings.method == method)].sort_values("seed")
        entry: dict[str, Any] = {
            "cells": [f"{env_id}/{condition}/{method}/seed_{s}" for s in seeds],
            "seeds": seeds,
            "final_returns": [float(v) for v in y[:, -1]],
            "final_return_mean": float(y[:, -1].mean()),
            "final_return_std": float(y[:, -1].std()),
            "late_returns": [float(v) for v in late.late],
            "late_return_mean": float(late.late.mean()),
            "curve_mean_return": float(y.mean()),
        }
        if with_success and rows.success_rate.notna().all():
            rates = rows[rows.timestep.isin(steps)].pivot_table(index="seed", columns="timestep", values="success_rate")
            r = rates.to_numpy(dtype=float)
            axes[0, 1].plot(steps, 100 * r.mean(0), color=color, label=label)
            axes[0, 1].fill_between(steps, 100 * r.min(0), 100 * r.max(0), color=color, alpha=0.2)
            entry["final_success_rates"] = [float(v) for v in r[:, -1]]
        record["curves"][key] = entry
    if band is not None:
        record["sanity_band"] = {k: band[k] for k in ("random_ai", "expert_ai") if k in band}
        if "expert_ai" in band:
            axes[0, 0].axhline(band["expert_ai"]["mean"], color="gray", ls="--", lw=1, label="expert's own AI half")
        axes[0, 0].axhline(band["random_ai"]["mean"], color="gray", ls=":", lw=1, label="random AI agent")
    if len(curve_keys) > 1:
        reference = record["curves"][curve_keys[-1]]
        for key in curve_keys[:-1]:
            entry = record["curves"][key]
            entry[f"final_return_ratio_to_{curve_keys[-1]}"] = entry["final_return_mean"] / reference["final_return_mean"]
            entry[f"late_return_ratio_to_{curve_keys[-1]}"] = entry["late_return_mean"] / reference["late_return_mean"]
            if band is not None:
                floor = band["random_ai"]["mean"]
                gain = (entry["final_return_mean"] - floor) / (reference["final_return_mean"] - floor)
                entry[f"final_gain_ratio_over_random_ai_to_{curve_keys[-1]}"] = gain
    axes[0, 0].set_xlabel("env steps")
    axes[0, 0].set_ylabel("true team return (real human, full access)")
    axes[0, 0].set_title(f"{env_id}, grid {grid}")
    axes[0, 0].legend(loc="lower right", fontsize="small")
    if with_success:
        axes[0, 1].set_xlabel("env steps")
        axes[0, 1].set_ylabel("success rate, % (band: min to max over seeds)")
        axes[0, 1].set_ylim(-3, 100)
        axes[0, 1].legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    return record, fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("grid", nargs="?", default="figure4_cheetah_cpu", help="a folder of benchmarks/results/experiments/")
    parser.add_argument(
        "--curves", nargs="+", default=["specified/pebble", "specified/sac"], help="condition/method of each curve"
    )
    parser.add_argument("--env", default=None, help="the env (default: the grid's only one)")
    parser.add_argument("--name", default=None, help="results/<name>.png and .json (default: learning_curves_<grid>)")
    args = parser.parse_args()
    bad = [key for key in args.curves if key.count("/") != 1]
    if bad:
        parser.error(f"--curves {bad}: each is condition/method, e.g. specified/pebble")
    record, fig = curves(args.grid, args.curves, args.env)
    name = args.name or f"learning_curves_{args.grid}"
    fig.savefig(RESULTS / f"{name}.png", dpi=120)
    record["command"] = f"python benchmarks/learning_curves.py {args.grid} --curves {' '.join(args.curves)}"
    (RESULTS / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(
        json.dumps(
            {k: {kk: vv for kk, vv in v.items() if not isinstance(vv, list)} for k, v in record["curves"].items()}, indent=2
        )
    )


if __name__ == "__main__":
    main()
