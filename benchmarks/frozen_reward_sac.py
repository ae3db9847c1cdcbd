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
That mode needs no reward model: ``--cell DIR`` in place of ``--model`` names the run by a cell
folder's ``config.json``, so the committed copy of the folder
(``benchmarks/results/experiments/<spec>/cells/<cell>/``) serves where the run's ``model.zip``
is not; the probe's candidate is then the one it scored at ``<spec>/<cell>/model.zip`` (the
cell being ``<env>/<condition>/<method>/seed_<k>``), wherever that was, and the JSON records
that path and no ``learned_reward_offset``.

``--rescale scale|affine`` (with ``--class-means``) asks whether the class means' range is what
slows SAC: the class means of RUNE seed 0's model span 0.83 (-0.31 to +0.52) where the true
classes span 2 (-1 to +1). ``scale`` multiplies every class mean by the true span over their span
(signs and ratios kept); ``affine`` maps their lowest and highest onto the true reward's -1 and
+1 (the order and the relative gaps between classes kept). The JSON records both the class means
and the rewards paid.

Usage::

    python benchmarks/frozen_reward_sac.py \
        --model runs/highway_rune_cpu/MAHighwayRight-v0/specified/rune/seed_0/model.zip --seed 0
    python benchmarks/frozen_reward_sac.py --model ... --class-means benchmarks/results/highway_reward_probe_rl_rune_seed0.json
    python benchmarks/frozen_reward_sac.py --seed 0 --class-means benchmarks/results/highway_reward_probe_rl_rune_seed0.json \
        --cell benchmarks/results/experiments/highway_rune_cpu/cells/MAHighwayRight-v0/specified/rune/seed_0
    python benchmarks/frozen_reward_sac.py ... --class-means ... --rescale scale --steps 40000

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


def class_means_of(probe_json: Path, cell: dict[str, Any], model_path: Path | None = None) -> tuple[dict[float, float], str]:
    """The learned reward's mean per true reward class for one run, from the probe's ``--models``
    JSON, and the run's ``model.zip`` as the probe recorded it.

    :param probe_json: ``benchmarks/highway_reward_probe.py --models``' JSON.
    :param cell: the run's cell (:func:`cell_of`).
    :param model_path: the run's ``model.zip``, where it is here: the candidate whose ``model`` is
        that file; without it, the candidate whose ``model`` was at
        ``<spec>/<env>/<condition>/<method>/seed_<k>/model.zip``, wherever that was.
    :raises ValueError: naming ``probe_json`` and the run where the probe scores no such run.
    """
    try:
        candidates = json.loads(probe_json.read_text())["candidates"]
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{str(probe_json)!r} is no probe JSON with 'candidates': {error}") from None
    tail = (cell["spec"], cell["env_id"], cell["condition"], cell["method"], f"seed_{cell['seed']}", "model.zip")
    for scored in candidates.values():
        recorded = Path(scored.get("model", ""))
        if model_path is not None:
            found = recorded.resolve() == model_path.resolve()
        else:
            found = recorded.parts[-len(tail) :] == tail
        if found:
            return {float(k): float(v) for k, v in scored["class_means"].items()}, scored["model"]
    run = str(model_path) if model_path is not None else "/".join(tail)
    raise ValueError(f"{str(probe_json)!r} scores no run at {run!r}; it scores {sorted(candidates)}")


RESCALES = ("scale", "affine")
RESCALE_TEXT = {"scale": "scaled to the true span", "affine": "mapped onto the true -1 to +1"}


def rescaled_class_means(means: dict[float, float], rescale: str | None) -> dict[float, float]:
    """The rewards paid for each true reward class: ``means`` itself, or rescaled to the true
    classes' span (``"scale"``: multiplied; ``"affine"``: lowest and highest onto the true ones).

    :param means: the learned reward's mean per true reward class (:func:`class_means_of`).
    :param rescale: ``None``, ``"scale"`` or ``"affine"``.
    :raises ValueError: naming ``rescale`` where it is none of those, or where the means are all
        equal, so that there is no span to rescale.
    """
    if rescale is None:
        return dict(means)
    if rescale not in RESCALES:
        raise ValueError(f"rescale {rescale!r} is none of {RESCALES}")
    classes, values = sorted(means), [means[c] for c in sorted(means)]
    spread = max(values) - min(values)
    if spread <= 0:
        raise ValueError(f"rescale {rescale!r}: the class means {values} are all equal, there is no span to rescale")
    factor = (classes[-1] - classes[0]) / spread
    if rescale == "scale":
        return {c: means[c] * factor for c in classes}
    return {c: classes[0] + (means[c] - min(values)) * factor for c in classes}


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


def cell_of(config_path: Path) -> dict[str, Any]:
    """The run's cell (spec, env, condition, method, seed, env kwargs) read from its grid
    ``config.json``.

    :param config_path: the ``config.json`` of a grid cell's folder (beside its ``model.zip``, or
        a committed copy of the folder).
    :raises ValueError: naming ``config_path`` where it is no file or no cell's config.
    """
    if not config_path.is_file():
        raise ValueError(f"no config.json at {str(config_path)!r}: pass a grid cell's model.zip or folder")
    try:
        config = json.loads(config_path.read_text())
        cell = {"spec": config["spec"], **config["cell"], "env_kwargs": config.get("env_kwargs", {})}
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{str(config_path)!r} is no grid cell's config.json: {error!r}") from None
    missing = [key for key in ("env_id", "condition", "method", "seed") if key not in cell]
    if missing:
        raise ValueError(f"{str(config_path)!r} is no grid cell's config.json: its cell has no {missing}")
    return cell


def train(args: argparse.Namespace, cell: dict[str, Any], means: dict[float, float] | None, out: Path) -> dict[str, Any]:
    """Train SAC on the frozen reward (or on its class means, ``means``) and evaluate it as a grid
    cell does; the result, also written to ``out``'s JSON after every evaluation."""
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_teampref.algorithms.checkpoint import load_learned_reward
    from sb3_teampref.envs.registry import make_env
    from sb3_teampref.experiments.cell import EVAL_SEED_OFFSET
    from sb3_teampref.experiments.team_evaluation import evaluate_team
    from sb3_teampref.rewards.learned_reward_env import LearnedRewardWrapper
    from sb3_teampref.zoo.run_builder import evaluate_zoo_strings, make_model, run_hyperparams

    th.set_num_threads(1)
    env_id = cell["env_id"]
    # the reward model only where there is one: the class means need none
    reward_model, offset = load_learned_reward(args.model) if args.model is not None else (None, None)
    paid = None if means is None else rescaled_class_means(means, args.rescale)
    if paid is not None:
        env = Monitor(class_mean_reward(make_env(env_id, **cell["env_kwargs"]), paid))
    else:
        env = Monitor(LearnedRewardWrapper(make_env(env_id, **cell["env_kwargs"]), reward_model, offset=offset))
    hyperparams = evaluate_zoo_strings(run_hyperparams(env_id, "sac", "cpu", n_timesteps=args.steps))
    model = make_model("sac", env, "MlpPolicy", args.seed, **hyperparams)
    eval_env = DummyVecEnv([lambda: make_env(env_id)])
    run = {"model": str(args.model)} if args.model is not None else {"model": args.probed_model, "cell": str(args.cell)}
    result: dict[str, Any] = {
        "reward_model_of": {**cell, **run, "learned_reward_offset": offset},
        "learner": "sac (the grid's reference learner and profile), on the frozen learned reward",
        "reward": ("class means of r_hat" + (f", {RESCALE_TEXT[args.rescale]}" if args.rescale else ""))
        if means is not None
        else "r_hat + offset",
        "class_means": None if means is None else {str(k): v for k, v in means.items()},
        "rescale": args.rescale,
        "paid": None if paid is None else {str(k): v for k, v in paid.items()},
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
                scores = evaluate_team(self.model, eval_env, args.eval_episodes, EVAL_SEED_OFFSET + args.seed)
                mean, std, success = scores["return_mean"], scores["return_std"], scores["success_rate"]
                result["evaluations"].append(
                    {
                        "timestep": int(self.num_timesteps),
                        "return_mean": mean,
                        "return_std": std,
                        "success_rate": success,
                        "wall_seconds": time.perf_counter() - started,
                    }
                )
                out.with_suffix(".json").write_text(json.dumps(result, indent=1))
                success_text = "n/a" if success is None else success
                print(f"step {self.num_timesteps}: team return {mean:.1f} +/- {std:.1f}, success {success_text}", flush=True)
            return True

    model.learn(args.steps, callback=Evaluate(), progress_bar=False)
    result["wall_seconds"] = time.perf_counter() - started
    policy_path = Path("runs") / f"{out.name}_policy.zip"
    policy_path.parent.mkdir(parents=True, exist_ok=True)
    model.policy.save(policy_path)
    result["policy"] = str(policy_path)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    return result


def reward_name(result: dict[str, Any]) -> str:
    """What SAC was paid in one of this script's JSONs, for a legend."""
    if not result.get("class_means"):
        return "the frozen learned reward"
    return f"its class means, {RESCALE_TEXT[result['rescale']]}" if result.get("rescale") else "its class means"


def plot(result: dict[str, Any], out: Path, compare: list[Path]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_return, ax_success) = plt.subplots(1, 2, figsize=(10, 3.6))
    curves = [(f"SAC on {reward_name(result)}", result["evaluations"])]
    for path in compare:
        other = json.loads(path.read_text())
        if isinstance(other, dict):  # another run of this script
            curves.append((f"SAC on {reward_name(other)}", other["evaluations"]))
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


def committed_cell(model_path: Path) -> Path | None:
    """The committed copy (``benchmarks/results/experiments/<spec>/cells/<cell>/``) of the folder
    of a run at ``<out>/<spec>/<cell>/model.zip``, where there is one; ``None`` elsewhere.

    :param model_path: the run's ``model.zip`` (not necessarily here).
    """
    parts = model_path.parts
    if len(parts) < 6 or model_path.name != "model.zip":
        return None
    folder = RESULTS / "experiments" / parts[-6] / "cells" / Path(*parts[-5:-1])
    return folder if (folder / "config.json").is_file() else None


def setup(argv: list[str] | None = None) -> tuple[argparse.Namespace, dict[str, Any], dict[float, float] | None, Path]:
    """The command line read and checked, before anything trains: the arguments, the run's cell,
    the class means (``None`` without ``--class-means``) and the output path without suffix.

    Bad input (a missing file, a cell folder without ``config.json``, a probe JSON that scores no
    such run) stops here, through ``parser.error``, naming the value.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    run = parser.add_mutually_exclusive_group(required=True)
    run.add_argument("--model", type=Path, help="a finished grid cell's TeamPbrlSAC model.zip")
    run.add_argument(
        "--cell",
        type=Path,
        help="with --class-means, in place of --model: a grid cell's folder with its config.json (a committed copy serves)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--eval-freq", type=int, default=5_000)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument(
        "--compare", type=Path, nargs="*", default=[], help="grid cells' evaluations.json, or this script's JSONs, to draw beside"
    )
    parser.add_argument("--class-means", type=Path, default=None, help="the probe's --models JSON: pay r_hat's class means")
    parser.add_argument(
        "--rescale", choices=RESCALES, default=None, help="with --class-means: pay the class means rescaled to the true span"
    )
    parser.add_argument("--name", default=None)
    args = parser.parse_args(argv)
    for name, value in (("--steps", args.steps), ("--eval-freq", args.eval_freq), ("--eval-episodes", args.eval_episodes)):
        if value <= 0:
            parser.error(f"{name} must be positive, got {value}")
    if args.rescale is not None and args.class_means is None:
        parser.error(f"--rescale {args.rescale!r} goes with --class-means: it rescales the class means")
    if args.cell is not None and args.class_means is None:
        parser.error(f"--cell {str(args.cell)!r} goes with --class-means: SAC on r_hat itself needs the run's --model")
    if args.model is not None and not args.model.is_file():
        hint = ""
        if args.class_means is not None and committed_cell(args.model) is not None:
            hint = f"; its class means need no model: --cell {str(committed_cell(args.model))!r}"
        parser.error(f"--model {str(args.model)!r} is no file{hint}")
    if args.class_means is not None and not args.class_means.is_file():
        parser.error(f"--class-means {str(args.class_means)!r} is no file")
    for path in args.compare:
        if not path.is_file():
            parser.error(f"--compare {str(path)!r} is no file")
    try:
        if args.model is not None:
            cell = cell_of(args.model.with_name("config.json"))
        else:
            if not args.cell.is_dir():
                parser.error(f"--cell {str(args.cell)!r} is no folder")
            cell = cell_of(args.cell / "config.json")
        means, args.probed_model = (
            (None, None) if args.class_means is None else class_means_of(args.class_means, cell, args.model)
        )
    except ValueError as error:
        parser.error(str(error))
    suffix = ("_class_means" if means is not None else "") + (f"_{args.rescale}" if args.rescale else "")
    name = args.name or f"{cell['spec']}_{cell['method']}_seed{cell['seed']}{suffix}_sac_seed{args.seed}"
    return args, cell, means, RESULTS / f"frozen_reward_sac_{name}"


def main(argv: list[str] | None = None) -> None:
    args, cell, means, out = setup(argv)
    result = train(args, cell, means, out)
    plot(result, out, args.compare)
    print(f"wrote {out.with_suffix('.json')} and .png")


if __name__ == "__main__":
    main()
