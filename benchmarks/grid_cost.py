"""Benchmark: what the shipped experiment grids cost, in core-hours, from measured steps per second.

For each profile (``cpu``, ``paper``) and domain family (MAHalfCheetah-v0 for MuJoCo,
MAHighwayRight-v0 for MA Highway), builds the grid's SAC reference cell (the same networks and
batch as its PbRL cells) through the experiment runner's own hyperparameter code, runs its seed
phase, then times env steps with one gradient step each, on one torch thread. The four models
run in turns, chunk by chunk, in one process, so their time ratios are measured under the same
machine load; absolute steps per second are then anchored to SB3 SAC's speed on
MAHalfCheetah-v0 measured by ``benchmarks/pbrl_vs_sac.py`` (two trainings side by side, one
thread each: ``benchmarks/results/pbrl_vs_sac_MAHalfCheetah-v0.json``).

A cell's cost is ``n_timesteps / steps_per_second`` plus its method's feedback seconds (queries,
reward-model training, relabeling), taken as measured at CPU scale by the methods benchmark
(``benchmarks/results/runs/MAHalfCheetah-v0/``: 100k steps, 950 labels). At the paper's
scale a run has more sessions and labels, so the feedback part is a lower bound; for PEBBLE and
RUNE it is small next to the SAC update either way.

Usage::

    python benchmarks/grid_cost.py                 # writes benchmarks/results/grid_cost.{json,png}
    python benchmarks/grid_cost.py --rounds 10
    python benchmarks/grid_cost.py --reuse         # the table again from the stored speeds
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
SPECS = ("figure4", "figure5", "appendix_highway", "figure4_cheetah_cpu")
FAMILY_ENV = {"mujoco": "MAHalfCheetah-v0", "highway": "MAHighwayRight-v0"}
#: benchmark algo name of the methods table -> method
METHOD_ALGO = {"pebble": "pbrl", "surf": "surf", "rune": "rune"}


def build(profile: str, env_id: str):
    """A SAC reference cell of ``profile`` on ``env_id``, past its seed phase."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    import sb3_teampref  # noqa: F401  (registers the envs)
    from sb3_teampref.experiments.cell import cell_hyperparams, evaluate_zoo_strings
    from sb3_teampref.experiments.spec import Cell, load_spec

    grid = {"envs": [env_id], "conditions": ["specified"], "methods": ["pebble"], "seeds": [0], "n_timesteps": 10**6}
    spec = load_spec({**grid, "profile": profile})
    kwargs = evaluate_zoo_strings(cell_hyperparams(spec, Cell(env_id, "specified", "sac", 0)))
    kwargs["buffer_size"] = 20_000
    model = SAC("MlpPolicy", gym.make(env_id), seed=0, **kwargs)
    model.learn(kwargs["learning_starts"])
    return model, kwargs


def measure(rounds: int, chunks: dict[str, int]) -> list[dict]:
    """Seconds per env step (with its gradient step) of each profile x family, in turns."""
    import torch as th

    th.set_num_threads(1)
    models = {}
    for profile in ("cpu", "paper"):
        for family, env_id in FAMILY_ENV.items():
            models[(profile, family)] = build(profile, env_id)
    seconds = dict.fromkeys(models, 0.0)
    steps = dict.fromkeys(models, 0)
    for _ in range(rounds):
        for key, (model, _) in models.items():
            t0 = time.perf_counter()
            model.learn(chunks[key[0]], reset_num_timesteps=False)
            seconds[key] += time.perf_counter() - t0
            steps[key] += chunks[key[0]]
    rows = []
    for (profile, family), (_, kwargs) in models.items():
        arch = (kwargs.get("policy_kwargs") or {}).get("net_arch", [256, 256])
        rows.append(
            {
                "profile": profile,
                "family": family,
                "env_id": FAMILY_ENV[family],
                "net_arch": arch,
                "batch_size": kwargs.get("batch_size", 256),
                "steps": steps[(profile, family)],
                "seconds_per_step_here": seconds[(profile, family)] / steps[(profile, family)],
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reuse", action="store_true", help="recompute the table from the speeds in grid_cost.json")
    parser.add_argument("--rounds", type=int, default=5, help="turns of the four models")
    parser.add_argument("--chunk-cpu", type=int, default=200, help="steps per turn, cpu profile")
    parser.add_argument("--chunk-paper", type=int, default=10, help="steps per turn, paper profile (2 x 1024, batch 1024)")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sb3_teampref import DOMAINS
    from sb3_teampref.experiments.spec import load_spec

    if args.reuse:
        rows = json.loads((RESULTS / "grid_cost.json").read_text())["speeds"]
    else:
        rows = measure(args.rounds, {"cpu": args.chunk_cpu, "paper": args.chunk_paper})
        (RESULTS / "grid_cost.json").write_text(json.dumps({"speeds": rows}, indent=2) + "\n")
    anchor = json.loads((RESULTS / "pbrl_vs_sac_MAHalfCheetah-v0.json").read_text())["algos"]["sac"]["steps_per_second_mean"]
    reference = next(r for r in rows if r["profile"] == "cpu" and r["family"] == "mujoco")["seconds_per_step_here"]
    speeds = {}
    for row in rows:
        row["ratio_to_cpu_mujoco"] = row["seconds_per_step_here"] / reference
        row["steps_per_second"] = anchor / row["ratio_to_cpu_mujoco"]
        speeds[(row["profile"], row["family"])] = row
        print(json.dumps(row), flush=True)
    feedback = {}
    runs = [json.loads(p.read_text()) for p in sorted((RESULTS / "runs" / "MAHalfCheetah-v0").glob("*.json"))]
    for method, algo in METHOD_ALGO.items():  # PEBBLE's first two runs predate feedback_seconds
        values = [r["feedback_seconds"] for r in runs if r["algo"] == algo and r.get("feedback_seconds") is not None]
        feedback[method] = sum(values) / len(values)
    table = {"anchor_sac_steps_per_second": anchor, "speeds": rows, "feedback_seconds_at_cpu_scale": feedback, "specs": {}}
    for name in SPECS:
        spec = load_spec(name)
        profile = "paper" if spec.profile == "paper" else "cpu"
        seconds = 0.0
        for cell in spec.cells():
            sps = speeds[(profile, DOMAINS[cell.env_id].family)]["steps_per_second"]
            seconds += spec.n_timesteps[cell.env_id] / sps + (0.0 if cell.is_reference else feedback[cell.method])
        table["specs"][name] = {"cells": len(spec.cells()), "profile": profile, "core_hours": seconds / 3600}
        print(f"{name}: {len(spec.cells())} cells, {seconds / 3600:,.0f} core-hours", flush=True)
    (RESULTS / "grid_cost.json").write_text(json.dumps(table, indent=2) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3))
    names = list(table["specs"])
    ax.barh(names, [table["specs"][n]["core_hours"] for n in names], color="tab:blue")
    ax.set_xscale("log")
    ax.set_xlabel("core-hours (one torch thread per cell), log scale")
    ax.set_title("Cost of the shipped experiment grids on this CPU")
    fig.tight_layout()
    fig.savefig(RESULTS / "grid_cost.png", dpi=120)


if __name__ == "__main__":
    main()
