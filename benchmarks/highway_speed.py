"""Benchmark: env steps per second of MA Highway vs stock highway-env, side by side.

Three envs, all with two controlled cars, continuous actions and traffic, stepped with
uniform random actions (reset on episode end) in one process, interleaved in rounds so that
machine load hits them alike:

* ``stock highway-fast-v0``: highway-env's fast variant as shipped (20 vehicles, 5 Hz
  simulation, 1 Hz policy) with ``MultiAgentAction`` / ``MultiAgentObservation`` Kinematics;
* ``stock, MA Highway settings``: the same env with MA Highway's frequencies and traffic
  (10 vehicles, 5 Hz simulation and policy), which isolates the cost of pandas and of the
  O(N^2) neighbour search;
* ``MAHighwayRight-v0``: this package's env (numpy observation and neighbour search),
  through the full ``TeamEnv`` wrapper, i.e. with the scripted human driver in the loop.

Usage::

    python benchmarks/highway_speed.py --steps 3000 --rounds 3

Writes ``benchmarks/results/highway_speed.json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def make_envs() -> dict:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers highway-fast-v0)

    import sb3_teampref  # noqa: F401  (registers MAHighwayRight-v0)

    multi_agent = {
        "controlled_vehicles": 2,
        "action": {"type": "MultiAgentAction", "action_config": {"type": "ContinuousAction"}},
        "observation": {"type": "MultiAgentObservation", "observation_config": {"type": "Kinematics"}},
    }
    matched = {**multi_agent, "vehicles_count": 10, "simulation_frequency": 5, "policy_frequency": 5}
    return {
        "stock highway-fast-v0": gym.make("highway-fast-v0", config=multi_agent),
        "stock, MA Highway settings": gym.make("highway-fast-v0", config=matched),
        "MAHighwayRight-v0": gym.make("MAHighwayRight-v0"),
    }


def steps_per_second(env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def plot(summary: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.barh(names, [summary[n]["mean"] for n in names], xerr=[summary[n]["std"] for n in names], capsize=4)
    ax.axvline(500, color="k", ls="--", lw=1, label="target: 500 steps/s")
    ax.set_xlabel("env steps / s (random actions, with traffic)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / "highway_speed.png", dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=3000, help="steps per env per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    envs = make_envs()
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for round_ in range(args.rounds):
        for name, env in envs.items():
            # The stock 1 Hz env is slow: a fifth of the steps keeps the rounds balanced.
            steps = args.steps // 5 if name == "stock highway-fast-v0" else args.steps
            rates[name].append(steps_per_second(env, steps, seed=round_))
            print(f"round {round_}: {name}: {rates[name][-1]:.0f} steps/s", flush=True)
    summary = {name: {"mean": float(np.mean(r)), "std": float(np.std(r)), "rounds": r} for name, r in rates.items()}
    ours = summary["MAHighwayRight-v0"]["mean"]
    result = {
        "steps_per_round": args.steps,
        "rounds": args.rounds,
        "steps_per_second": summary,
        "ratio_vs_stock_highway_fast": ours / summary["stock highway-fast-v0"]["mean"],
        "ratio_vs_stock_same_settings": ours / summary["stock, MA Highway settings"]["mean"],
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "highway_speed.json").write_text(json.dumps(result, indent=2) + "\n")
    plot(summary)
    print("| env | steps/s |\n|---|---|")
    for name, stat in summary.items():
        print(f"| {name} | {stat['mean']:.0f} ± {stat['std']:.0f} |")
    print(
        f"ratio vs stock highway-fast-v0: {result['ratio_vs_stock_highway_fast']:.1f}x; "
        f"vs stock with the same settings: {result['ratio_vs_stock_same_settings']:.1f}x"
    )


if __name__ == "__main__":
    main()
