"""Benchmark: SAC from scratch on a finished run's frozen learned reward (issue 33).

PbRL on MA Highway can fall short for two different reasons: the learned reward's shape (its
ranking of Table 5's classes, its scale), or the online loop around it (labels asked while the
policy changes, the reward refitted and the buffer relabeled 32 times). This script takes the
second away: it trains the grid's SAC reference learner (the run builder's ``sac`` entry of the
profile, one torch thread) from scratch on one finished TeamPbrlSAC run's final reward model,
frozen (:class:`~sb3_teampref.rewards.learned_reward_env.LearnedRewardWrapper`: ``r_hat(s_t,
a_t)``, the ensemble mean, plus the run's ``learned_reward_offset``), and evaluates it on the true
team reward exactly as a grid cell does (``evaluate_policy``, deterministic, reset seed
``EVAL_SEED_OFFSET + seed`` before each evaluation), so its curve pairs with the grid's cells of
the same seed. If SAC on a reward model that ranks the classes right reaches the SAC
reference's success, the shape suffices and the gap is the online loop's; if not, the shape.

``--class-means PROBE_JSON`` takes the learned reward's error within each of Table 5's reward
classes away as well: SAC is paid, for each step, the run's learned-reward mean over the probe's
held-out steps of that step's true reward class (``class_means`` of
``benchmarks/highway_reward_probe.py --models``' JSON), i.e. the true reward passed through
``r_hat``'s class means. If SAC learns on that and not on ``r_hat`` itself, the error within a
class (``r_hat``'s spread over states of one class, which a policy can seek out) is what stops it.

Usage::

    python benchmarks/frozen_reward_sac.py \
        --model runs/highway_rune_cpu/MAHighwayRight-v0/specified/rune/seed_0/model.zip --seed 0
    python benchmarks/frozen_reward_sac.py --model ... --class-means benchmarks/results/highway_reward_probe_rl_rune_seed0.json

Writes ``benchmarks/results/frozen_reward_sac_<name>.json`` and ``.png`` (``--name``; default
the run's spec and seed), the JSON after every evaluation, so a killed run keeps its curve, and
the final SAC policy as ``runs/frozen_reward_sac_<name>_policy.zip`` (``SACPolicy.load``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

RESULTS = Path(__file__).parent / "results"


def class_means_of(probe_json: Path, model_path: Path) -> dict[float, float]:
    """The learned reward's mean per true reward class for the run of ``model_path``, from the
    probe's ``--models`` JSON (its candidate whose ``model`` is that run)."""
    candidates = json.loads(probe_json.read_text())["candidates"]
    for scored in candidates.values():
        if Path(scored.get("model", "")).resolve() == model_path.resolve():
            return {float(k): float(v) for k, v in scored["class_means"].items()}
    raise ValueError(f"{str(probe_json)!r} scores no run at {str(model_path)!r}; it scores {sorted(candidates)}")


def class_mean_reward(env: Any, means: dict[float, float]) -> Any:
    """``env`` paid ``means[r]`` for a step whose true reward is ``r`` (an error for a reward
    outside the classes)."""
    import gymnasium as gym

    classes = np.array(sorted(means))

    def to_class_mean(reward: float) -> float:
        nearest = classes[np.argmin(np.abs(classes - reward))]
        if abs(nearest - reward) > 1e-6:
            raise ValueError(f"true reward {reward} is in no class of {classes.tolist()}")
        return means[float(nearest)]

    return gym.wrappers.TransformReward(env, to_class_mean)


def cell_of(model_path: Path) -> dict[str, Any]:
    """The run's cell (spec, env, condition, method, seed) read from its grid ``config.json``."""
    config_path = model_path.with_name("config.json")
    if not config_path.is_file():
        raise FileNotFoundError(f"no config.json beside {str(model_path)!r}: pass a grid cell's model.zip")
    config = json.loads(config_path.read_text())
    return {"spec": config["spec"], **config["cell"], "env_kwargs": config.get("env_kwargs", {})}


def train(args: argparse.Namespace, out: Path) -> dict[str, Any]:
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_teampref.algorithms.checkpoint import load_learned_reward
    from sb3_teampref.envs.registry import make_env
    from sb3_teampref.experiments.cell import EVAL_SEED_OFFSET
    from sb3_teampref.rewards.learned_reward_env import LearnedRewardWrapper
    from sb3_teampref.zoo.run_builder import evaluate_zoo_strings, make_model, run_hyperparams

    th.set_num_threads(1)
    cell = cell_of(args.model)
    env_id = cell["env_id"]
    reward_model, offset = load_learned_reward(args.model)
    if args.class_means is not None:
        means = class_means_of(args.class_means, args.model)
        env = Monitor(class_mean_reward(make_env(env_id, **cell["env_kwargs"]), means))
    else:
        env = Monitor(LearnedRewardWrapper(make_env(env_id, **cell["env_kwargs"]), reward_model, offset=offset))
    hyperparams = evaluate_zoo_strings(run_hyperparams(env_id, "sac", "cpu", n_timesteps=args.steps))
    model = make_model("sac", env, "MlpPolicy", args.seed, **hyperparams)
    eval_env = DummyVecEnv([lambda: make_env(env_id)])
    result: dict[str, Any] = {
        "reward_model_of": {**cell, "model": str(args.model), "learned_reward_offset": offset},
        "learner": "sac (the grid's reference learner and profile), on the frozen learned reward",
        "reward": "class means of r_hat" if args.class_means is not None else "r_hat + offset",
        "class_means": None if args.class_means is None else {str(k): v for k, v in means.items()},
        "seed": args.seed,
        "steps": args.steps,
        "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes,
        "hyperparams": {k: repr(v) for k, v in hyperparams.items()},
        "evaluations": [],
    }
    started = time.perf_counter()

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % args.eval_freq == 0:
                ends: list[bool] = []

                def record(local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
                    if local_vars["done"] and "is_success" in local_vars["info"]:
                        ends.append(bool(local_vars["info"]["is_success"]))

                eval_env.seed(EVAL_SEED_OFFSET + args.seed)
                mean, std = evaluate_policy(
                    self.model, eval_env, n_eval_episodes=args.eval_episodes, deterministic=True, warn=False, callback=record
                )
                result["evaluations"].append(
                    {
                        "timestep": int(self.num_timesteps),
                        "return_mean": float(mean),
                        "return_std": float(std),
                        "success_rate": float(np.mean(ends)) if ends else None,
                        "wall_seconds": time.perf_counter() - started,
                    }
                )
                out.with_suffix(".json").write_text(json.dumps(result, indent=1))
                success = np.mean(ends) if ends else "n/a"
                print(f"step {self.num_timesteps}: team return {mean:.1f} +/- {std:.1f}, success {success}", flush=True)
            return True

    model.learn(args.steps, callback=Evaluate(), progress_bar=False)
    result["wall_seconds"] = time.perf_counter() - started
    policy_path = Path("runs") / f"{out.name}_policy.zip"
    policy_path.parent.mkdir(parents=True, exist_ok=True)
    model.policy.save(policy_path)
    result["policy"] = str(policy_path)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    return result


def plot(result: dict[str, Any], out: Path, compare: list[Path]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_return, ax_success) = plt.subplots(1, 2, figsize=(10, 3.6))
    name = "its class means" if result.get("class_means") else "the frozen learned reward"
    curves = [(f"SAC on {name}", result["evaluations"])]
    for path in compare:
        other = json.loads(path.read_text())
        if isinstance(other, dict):  # another run of this script
            curves.append(
                (f"SAC on {'its class means' if other.get('class_means') else 'the frozen learned reward'}", other["evaluations"])
            )
        else:  # a grid cell's evaluations.json
            curves.append((f"{path.parent.parent.name}/{path.parent.name} ({path.parts[-6]})", other))
    for label, evaluations in curves:
        steps = [e["timestep"] for e in evaluations]
        ax_return.plot(steps, [e["return_mean"] for e in evaluations], label=label)
        ax_success.plot(steps, [e["success_rate"] or 0.0 for e in evaluations], label=label)
    ax_return.set(xlabel="steps", ylabel="team return (true reward, 20 episodes)")
    ax_success.set(xlabel="steps", ylabel="success rate")
    ax_return.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, required=True, help="a finished grid cell's TeamPbrlSAC model.zip")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--eval-freq", type=int, default=5_000)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument(
        "--compare", type=Path, nargs="*", default=[], help="grid cells' evaluations.json, or this script's JSONs, to draw beside"
    )
    parser.add_argument("--class-means", type=Path, default=None, help="the probe's --models JSON: pay r_hat's class means")
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    for name, value in (("--steps", args.steps), ("--eval-freq", args.eval_freq), ("--eval-episodes", args.eval_episodes)):
        if value <= 0:
            parser.error(f"{name} must be positive, got {value}")
    if not args.model.is_file():
        parser.error(f"--model {str(args.model)!r} is no file")
    if args.class_means is not None and not args.class_means.is_file():
        parser.error(f"--class-means {str(args.class_means)!r} is no file")
    for path in args.compare:
        if not path.is_file():
            parser.error(f"--compare {str(path)!r} is no file")
    cell = cell_of(args.model)
    means = "_class_means" if args.class_means is not None else ""
    name = args.name or f"{cell['spec']}_{cell['method']}_seed{cell['seed']}{means}_sac_seed{args.seed}"
    out = RESULTS / f"frozen_reward_sac_{name}"
    result = train(args, out)
    plot(result, out, args.compare)
    print(f"wrote {out.with_suffix('.json')} and .png")


if __name__ == "__main__":
    main()
