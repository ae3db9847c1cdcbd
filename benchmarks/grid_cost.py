"""Benchmark: what each shipped experiment grid costs, in core-hours, from the shipped cells.

Fits :mod:`sb3_teampref.experiments.cost`'s per-unit costs (a training step per env and
learner, a feedback session's seconds per labelled pair per family, method and schedule, an
evaluation episode) to every finished cell under ``benchmarks/results/experiments/*/cells/``
(means over the distinct cells, cells with a pause found in their evaluations left out of the
fit; the JSON's ``fitted_cells`` lists them, ``units.fitted_on`` which cells gave each unit), then
checks the model against every shipped cell's ``train_seconds``, in sample and leave one out
(the cell refitted away, all specs' copies of it), per cell, per env and method, and per spec.
``benchmarks/results/runs/*/*.json`` (the runs of the retired ``pbrl_vs_sac.py``, last commit
``010938b``, most with SIGSTOP pauses in their seconds) are compared, not fitted. Nothing trains; it reads the measurements only.

Usage::

    python benchmarks/grid_cost.py          # writes benchmarks/results/grid_cost.{json,png}
"""

from __future__ import annotations

import json
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
TARGET = 0.25


def _error(predicted: float, measured: float) -> float:
    return predicted / measured - 1.0


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sb3_teampref.experiments.cost import (
        SHIPPED_COSTS,
        cell_work,
        fit_cost_model,
        load_measured_cells,
        predict_spec,
    )
    from sb3_teampref.experiments.spec import Cell, load_spec, shipped_specs

    cells = load_measured_cells(RESULTS / "experiments")
    model = fit_cost_model(cells)
    fitted, shipped = model.to_dict(), SHIPPED_COSTS.to_dict()
    drift = [
        (part, key)
        for part in ("step_seconds", "pair_seconds", "episode_seconds")
        for key, value in fitted[part].items()
        if abs(value - shipped[part].get(key, 0.0)) > 1e-5 * abs(value)
    ]
    if drift:
        print(f"SHIPPED_COSTS in cost.py differs from this fit at {drift}; the fit:")
        print(json.dumps(fitted, indent=1))
    spec_out = {}  # leave one spec out: the spec's cells (all copies) refitted away
    for name in sorted({c.spec for c in cells}):
        held = {c.cell_id for c in cells if c.spec == name}
        spec_out[name] = fit_cost_model([o for o in cells if o.cell_id not in held])
    rows = []
    for c in cells:
        loo_model = fit_cost_model([o for o in cells if o.cell_id != c.cell_id])
        inside, loo = model.predict(c.work), loo_model.predict(c.work)
        try:
            lso = spec_out[c.spec].predict(c.work)
        except KeyError:  # no other spec's cell prices this unit
            lso = {"train_seconds": None, "sources": {"step": "none"}}
        rows.append(
            {
                "spec": c.spec,
                "cell": c.key,
                "learner": c.work.learner,
                "git_commit": c.git_commit,
                "measured_train_seconds": c.train_seconds,
                "measured_feedback_seconds": c.feedback_seconds,
                "paused_seconds": c.paused_seconds,
                "paused_intervals_ending_at": c.paused_intervals,
                "predicted_train_seconds": inside["train_seconds"],
                "loo_predicted_train_seconds": loo["train_seconds"],
                "error": _error(inside["train_seconds"], c.train_seconds),
                "loo_error": _error(loo["train_seconds"], c.train_seconds),
                "loo_step_source": loo["sources"]["step"],
                "lso_predicted_train_seconds": lso["train_seconds"],
                "lso_error": None if lso["train_seconds"] is None else _error(lso["train_seconds"], c.train_seconds),
                "lso_step_source": lso["sources"]["step"],
                "measured_wall_seconds": c.wall_seconds,
                "predicted_wall_seconds": inside["wall_seconds"],
            }
        )

    def summary(selected: list[dict]) -> dict:
        out = {"cells": len(selected), "paused_cells": sum(r["paused_seconds"] > 0 for r in selected)}
        modes = (
            ("in_sample", "predicted_train_seconds", "error"),
            ("leave_one_out", "loo_predicted_train_seconds", "loo_error"),
            ("leave_one_spec_out", "lso_predicted_train_seconds", "lso_error"),
        )
        for mode, key, error in modes:
            priced = [r for r in selected if r[key] is not None]
            if not priced:
                out[mode] = None
                continue
            measured = sum(r["measured_train_seconds"] for r in priced)
            predicted = sum(r[key] for r in priced)
            clean = [r for r in priced if r["paused_seconds"] == 0]
            out[mode] = {
                "cells_priced": len(priced),
                "measured_train_core_hours": measured / 3600,
                "predicted_train_core_hours": predicted / 3600,
                "error": _error(predicted, measured),
                "error_without_paused_cells": _error(sum(r[key] for r in clean), sum(r["measured_train_seconds"] for r in clean))
                if clean
                else None,
                "max_abs_cell_error": max(abs(r[error]) for r in priced),
            }
        return out

    by_spec = {s: summary([r for r in rows if r["spec"] == s]) for s in sorted({r["spec"] for r in rows})}
    by_env_method = {}
    unique = {(r["cell"], r["git_commit"]): r for r in rows}.values()
    for env, learner in sorted({(r["cell"].split("/")[0], r["learner"]) for r in unique}):
        by_env_method[f"{env}|{learner}"] = summary(
            [r for r in unique if r["cell"].startswith(env + "/") and r["learner"] == learner]
        )
    specs = {}
    for name in shipped_specs():
        spec = load_spec(name)
        prediction = predict_spec(spec, model)
        sources = sorted(
            {v for r in prediction["per_cell"].values() for v in r["sources"].values() if v not in ("measured", "none")}
        )
        specs[name] = {
            "cells": prediction["cells"],
            "profile": spec.profile,
            "core_hours": prediction["core_hours"],
            "train_core_hours": prediction["train_seconds"] / 3600,
            "minutes_per_cell": sorted({round(r["wall_seconds"] / 60) for r in prediction["per_cell"].values()}),
            "unmeasured_units": sources,
            "checked_against": by_spec.get(name),
        }
        print(f"{name}: {prediction['cells']} cells, {prediction['core_hours']:,.1f} core-hours predicted", flush=True)
    runs = []
    for path in sorted((RESULTS / "runs").glob("*/*.json")):
        run = json.loads(path.read_text())
        env_id = run.get("env", path.parent.name)
        method = {"pbrl": "pebble"}.get(run["algo"], run["algo"])
        grid = {"envs": [env_id], "seeds": [run["seed"]], "n_timesteps": run["steps"], "profile": "cpu"}
        ref = method in ("sac", "fastsac")
        grid.update(conditions=[] if ref else ["specified"], methods=[] if ref else [method], references=[method] if ref else [])
        spec = load_spec(grid)
        work = cell_work(spec, Cell(env_id, "specified", method, run["seed"]))
        predicted = model.predict(work)["train_seconds"]
        runs.append(
            {
                "run": str(path.relative_to(RESULTS)),
                "measured_train_seconds": run["train_seconds"],
                "predicted_train_seconds": predicted,
                "error": _error(predicted, run["train_seconds"]),
            }
        )
    table = {
        "method": "per-unit costs fitted to the shipped cells (means over distinct cells without pauses); "
        "errors are predicted / measured train_seconds - 1, in sample, leave one out (the cell refitted away; "
        "a spec's total is then exact wherever its cells are all of a unit's cells, as the mean's leave-one-out "
        "predictions sum to the total) and leave one spec out (all the spec's cells refitted away)",
        "target_abs_error_per_spec": TARGET,
        "fitted_cells": sorted({c.name for c in cells}),
        "misses": {
            name: {mode: s[mode]["error"] for mode in ("in_sample", "leave_one_out", "leave_one_spec_out") if s[mode]}
            for name, s in by_spec.items()
            if max(abs(s[mode]["error"]) for mode in ("in_sample", "leave_one_out", "leave_one_spec_out") if s[mode]) > TARGET
        },
        "units": model.to_dict(),
        "specs": specs,
        "checked_per_spec": by_spec,
        "checked_per_env_and_learner": by_env_method,
        "cells": rows,
        "pbrl_vs_sac_runs_not_fitted": runs,
    }
    (RESULTS / "grid_cost.json").write_text(json.dumps(table, indent=1) + "\n")
    for name, s in by_spec.items():
        i, o = s["in_sample"], s["leave_one_out"]
        print(
            f"{name:22s} {s['cells']:3d} cells  measured {i['measured_train_core_hours']:6.2f} h  in-sample {i['error']:+.1%}"
            f"  LOO {o['error']:+.1%}  (no paused: {o['error_without_paused_cells']:+.1%})"
            + (f"  spec out {s['leave_one_spec_out']['error']:+.1%}" if s["leave_one_spec_out"] else "  spec out: unpriced")
        )
    for name, s in by_env_method.items():
        print(
            f"{name:36s} {s['cells']:3d} cells  in-sample {s['in_sample']['error']:+.1%}  LOO {s['leave_one_out']['error']:+.1%}"
        )

    fig, ax = plt.subplots(figsize=(6, 5))
    colors = {}
    for r in rows:
        color = colors.setdefault(r["learner"], f"C{len(colors)}")
        marker = "x" if r["paused_seconds"] else "o"
        ax.scatter(r["measured_train_seconds"] / 60, r["loo_predicted_train_seconds"] / 60, c=color, marker=marker, s=24)
    for learner, color in colors.items():
        ax.scatter([], [], c=color, label=learner)
    ax.scatter([], [], c="k", marker="x", label="pause found (not fitted)")
    top = max(r["measured_train_seconds"] for r in rows) / 60 * 1.1
    ax.plot([0, top], [0, top], "k-", lw=0.8)
    ax.plot([0, top], [0, top * (1 + TARGET)], "k:", lw=0.6)
    ax.plot([0, top], [0, top * (1 - TARGET)], "k:", lw=0.6)
    ax.set_xlabel("measured train minutes (result.json)")
    ax.set_ylabel("predicted train minutes (leave one out)")
    ax.set_title("grid cost model against the shipped cells (dotted: +-25 %)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "grid_cost.png", dpi=120)


if __name__ == "__main__":
    main()
