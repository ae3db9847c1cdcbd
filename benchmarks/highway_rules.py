"""Benchmark: what MA Highway's crash, barrier and steering rules change, with simple drivers.

Issue 13 asks why the paper's centralised SAC expert (both cars, on Table 5's team reward)
failed on MA Highway, and to change the domain as little as that needs. This script measures
the evidence behind the three rules that MA Highway sets where the paper is silent
(``docs/guide/domains.md``, "Changes to the domain"), under two rule sets side by side:

* ``highway-env``: highway-env's rules: a crash ends the episode, no barriers (a car may drive
  off the road and on), steering ±45°;
* ``MA Highway``: the package's defaults: a crash is absorbing (−1 per step to the end), the
  road's barriers make leaving it a crash, steering ±10°.

Three centralised drivers of both cars, 20 seeded episodes each:

* ``zero``: zero actions (both cars keep lane and speed);
* ``random``: uniform random joint actions;
* ``scripted``: :class:`~sb3_teampref.humans.drivers.ScriptedTeamDriver`, a hand-written
  controller of both cars: the human car follows IDM at 15 m/s in its lane until the AI car
  has passed, the AI car moves to the preferred lane, passes at up to 35 m/s and merges back
  ahead. It reads the simulator's state, not the observation: it shows that the task can be
  solved by a controller of both cars, and is no human of the study.

Usage::

    python benchmarks/highway_rules.py --episodes 20

Writes ``benchmarks/results/highway_rules.json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
TASKS = ("Right", "Left", "Middle")


def rule_sets() -> dict[str, dict]:
    wide = np.pi / 4  # highway-env's ContinuousAction.STEERING_RANGE
    return {
        "highway-env": {
            "crash_terminal": True,
            "offroad_crash": False,
            "action": {
                "type": "MultiAgentAction",
                "action_config": {"type": "ContinuousAction", "steering_range": [-wide, wide]},
            },
        },
        "MA Highway": {},  # the package's defaults
    }


def run(task: str, config: dict, driver: str, episodes: int) -> dict:
    import gymnasium as gym

    import sb3_teampref  # noqa: F401  (registers the base envs)
    from sb3_teampref.envs.highway import TeamHighwayEnv
    from sb3_teampref.humans.drivers import ScriptedTeamDriver

    env = gym.make(f"sb3_teampref/HighwayOvertake{task}-v0", config=config)
    env.action_space.seed(0)
    base: TeamHighwayEnv = env.unwrapped
    scripted = ScriptedTeamDriver.for_env(base)
    returns, successes, crashes, lengths, first_off = [], [], [], [], []
    for episode in range(episodes):
        env.reset(seed=1000 + episode)
        scripted.reset()
        total, off_at, steps = 0.0, None, 0
        while True:
            if driver == "zero":
                joint = np.zeros(4, dtype=np.float32)
            elif driver == "random":
                joint = env.action_space.sample()
            else:
                joint = scripted(base)
            _, reward, terminated, truncated, info = env.step(joint)
            total, steps = total + float(reward), steps + 1
            either_off = not (base._on_road(base.ai_vehicle.position[1]) and base._on_road(base.human_vehicle.position[1]))
            if either_off and off_at is None:
                off_at = steps
            if terminated or truncated:
                break
        returns.append(total)
        successes.append(bool(info["is_success"]))
        crashes.append(bool(info["crashed"]))
        lengths.append(steps)
        first_off.append(off_at if off_at is not None else steps)
    env.close()
    return {
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "success_rate": float(np.mean(successes)),
        "crash_rate": float(np.mean(crashes)),
        "episode_length_mean": float(np.mean(lengths)),
        "median_step_either_car_leaves_road": float(np.median(first_off)),
        "episodes": episodes,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", default=str(RESULTS / "highway_rules"))
    args = parser.parse_args(argv)
    if args.episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {args.episodes}")

    start = time.time()
    rows = []
    for rules, config in rule_sets().items():
        for driver in ("zero", "random", "scripted"):
            for task in TASKS if driver == "scripted" else TASKS[:1]:
                rows.append(
                    {"rules": rules, "driver": driver, "task": f"MAHighway{task}-v0", **run(task, config, driver, args.episodes)}
                )
                print(json.dumps(rows[-1]), flush=True)
    record = {"rows": rows, "wall_seconds": round(time.time() - start, 1)}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    labels = [
        f"{r['driver']}\n{r['task'].replace('MAHighway', '').replace('-v0', '')}" for r in rows if r["rules"] == "MA Highway"
    ]
    x = np.arange(len(labels))
    for offset, rules in ((-0.2, "highway-env"), (0.2, "MA Highway")):
        subset = [r for r in rows if r["rules"] == rules]
        axes[0].bar(x + offset, [r["return_mean"] for r in subset], 0.4, yerr=[r["return_std"] for r in subset], label=rules)
        axes[1].bar(x + offset, [r["success_rate"] for r in subset], 0.4, label=rules)
    for ax, title in zip(axes, ("team return", "success rate"), strict=True):
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_title(title)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"MA Highway rules, {args.episodes} episodes per bar")
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)
    print(f"wrote {out.with_suffix('.json')} and .png ({record['wall_seconds']} s)")


if __name__ == "__main__":
    main()
