"""``python -m sb3_teampref.humans.train_oracle``: train a full-body SAC expert, export it as a human oracle.

Appendix C.4 of the paper: the simulated human is a full-body SAC expert trained on the true
reward, restricted to the human's action dimensions. This command trains that expert with RL
Zoo's tuned SAC values (:data:`~sb3_teampref.humans.train_oracle.ZOO_SAC`), keeps resumable
checkpoints, and exports the deterministic actor as a small ``.npz`` next to a provenance JSON
(command, seed, steps, evaluation return). ``python -m sb3_teampref.cli.train_oracle`` is the
same command.

Usage::

    python -m sb3_teampref.humans.train_oracle --env HalfCheetah-v5 --seed 0 \
        --steps 300000 --out sb3_teampref/humans/oracles --workdir runs/oracle_halfcheetah_s0

The same command trains the paper's alternative MA Highway human (appendix C.4): a
centralised SAC on the team reward of a highway base env, e.g.
``--env sb3_teampref/HighwayOvertakeRight-v0``; pass the exported ``.npz`` as
``human_policies``. ``--demonstrations N`` first puts N episodes of the scripted centralised
driver (:class:`~sb3_teampref.humans.drivers.ScriptedTeamDriver`) in the replay buffer, which
SAC then learns from off-policy (an addition to the paper's recipe, recorded in the provenance).
``--normalize-obs`` trains behind SB3's ``VecNormalize`` (observations only, as RL Zoo's
``normalize`` key does); its statistics are checkpointed with the model, saved with the best
model, and folded into the exported actor, which therefore takes raw observations.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_teampref.algorithms.fast_sac import FastSAC
from sb3_teampref.humans.policies import ORACLE_DIR, export_sac_actor
from sb3_teampref.humans.train_oracle import (
    ZOO_SAC,
    _Checkpoint,
    _EvalCallbackBySuccess,
    _SaveNormalizerOnNewBest,
    add_demonstrations,
    grow_replay_buffer,
)

__all__ = ["main"]


def main(argv: list[str] | None = None) -> None:
    """Train (or resume) the expert, then export its best actor and the provenance JSON.

    :param argv: the flags; default ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="HalfCheetah-v5")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--stop-at", type=float, default=None, help="stop early once eval return reaches this")
    parser.add_argument("--eval-freq", type=int, default=10_000)
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="gym.make kwargs as JSON, e.g. '{\"config\": {...}}'")
    parser.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation during training")
    parser.add_argument("--final-episodes", type=int, default=20, help="episodes of the exported actor's evaluation")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(ORACLE_DIR))
    parser.add_argument("--workdir", default=None)
    parser.add_argument("--name", default=None, help="oracle file stem (default: <env>_seed<seed>)")
    parser.add_argument(
        "--demonstrations",
        type=int,
        default=0,
        help="MA Highway only: episodes of the scripted centralised driver put in the replay buffer before training",
    )
    parser.add_argument(
        "--normalize-obs",
        action="store_true",
        help="train behind VecNormalize(norm_obs=True, norm_reward=False); the exported actor folds it in",
    )
    parser.add_argument(
        "--select-by",
        choices=("return", "success"),
        default="return",
        help="the model to export: the evaluation of the best mean return (SB3's EvalCallback), "
        "or of the best success rate, ties broken by return (envs that report is_success)",
    )
    args = parser.parse_args(argv)
    if args.select_by == "success" and args.stop_at is not None:
        parser.error("--stop-at stops on the best mean return; it cannot be combined with --select-by success")
    if args.demonstrations < 0:
        parser.error(f"--demonstrations must be >= 0 episodes, got {args.demonstrations}")

    th.set_num_threads(args.threads)
    name = args.name or f"{args.env.split('/')[-1].split('-')[0].lower()}_seed{args.seed}"
    workdir = Path(args.workdir or f"runs/oracle_{name}")
    workdir.mkdir(parents=True, exist_ok=True)
    hyper = ZOO_SAC.get(args.env, {})

    def make_env() -> gym.Env:
        return Monitor(gym.make(args.env, **args.env_kwargs))

    if args.select_by == "success":
        probe = make_env()
        probe.reset(seed=args.seed)
        reports_success = "is_success" in probe.step(probe.action_space.sample())[-1]
        probe.close()
        if not reports_success:
            parser.error(f"--select-by success needs an env that reports is_success; {args.env!r} does not")

    env: gym.Env | VecNormalize = make_env()
    eval_env: gym.Env | VecNormalize = make_env()
    if args.normalize_obs:
        # Observations only: the reward SAC learns from stays the true team reward.
        if (workdir / "last.zip").exists():
            env = VecNormalize.load(str(workdir / "last_vecnormalize.pkl"), DummyVecEnv([make_env]))
        else:
            env = VecNormalize(DummyVecEnv([make_env]), norm_obs=True, norm_reward=False)
        # EvalCallback copies the training statistics into it before each evaluation.
        eval_env = VecNormalize(DummyVecEnv([make_env]), norm_obs=True, norm_reward=False, training=False)
    demo_env, demo_steps = None, 0
    if args.demonstrations:
        demo_env = gym.make(args.env, **args.env_kwargs)
        if not hasattr(demo_env.unwrapped, "ai_vehicle"):
            parser.error(f"--demonstrations drives MA Highway's two cars; {args.env!r} is not an MA Highway base env")
        demo_steps = args.demonstrations * int(
            demo_env.unwrapped.config["duration"] * demo_env.unwrapped.config["policy_frequency"]
        )
    if (workdir / "last.zip").exists():
        model = FastSAC.load(workdir / "last.zip", env=env)
        model.load_replay_buffer(workdir / "last_buffer.pkl")
        buffer = model.replay_buffer
        held = buffer.buffer_size if buffer.full else buffer.pos
        # Room for the rest of the run (a resume with more --steps), up to SAC's 1M + demonstrations.
        grow_replay_buffer(buffer, min(held + max(0, args.steps - model.num_timesteps), 1_000_000 + demo_steps))
        print(f"resuming from step {model.num_timesteps}", flush=True)
    else:
        # RL Zoo keeps SAC's 1M-transition buffer; a run shorter than that never fills it, so
        # sizing the buffer to the run changes nothing but memory and checkpoint size.
        buffer_size = min(1_000_000, args.steps)
        model = FastSAC("MlpPolicy", env, seed=args.seed, verbose=0, buffer_size=buffer_size + demo_steps, **hyper)
        if args.demonstrations:
            demonstrations = add_demonstrations(model, demo_env, args.demonstrations, seed=100_000 + 1000 * args.seed)
            (workdir / "demonstrations.json").write_text(json.dumps(demonstrations, indent=2) + "\n")
            print(f"demonstrations: {json.dumps(demonstrations)}", flush=True)
    on_new_best: list[BaseCallback] = []
    if args.stop_at is not None:
        on_new_best.append(StopTrainingOnRewardThreshold(args.stop_at, verbose=1))
    if args.normalize_obs:
        on_new_best.append(_SaveNormalizerOnNewBest(workdir / "best_vecnormalize.pkl"))
    eval_cb = (_EvalCallbackBySuccess if args.select_by == "success" else EvalCallback)(
        eval_env,
        n_eval_episodes=args.eval_episodes,
        eval_freq=args.eval_freq,
        best_model_save_path=str(workdir),
        log_path=str(workdir),
        callback_on_new_best=CallbackList(on_new_best) if on_new_best else None,
        verbose=1,
    )
    for callback in on_new_best:
        callback.parent = eval_cb  # StopTrainingOnRewardThreshold reads the best mean reward there
    previous = workdir / "evaluations.npz"
    if model.num_timesteps > 0 and previous.exists():
        # Resume the evaluation history too, so a resumed run never replaces its best model
        # with a worse one and the log keeps the whole curve.
        history = np.load(previous)
        eval_cb.evaluations_timesteps = history["timesteps"].tolist()
        eval_cb.evaluations_results = history["results"].tolist()
        eval_cb.evaluations_length = history["ep_lengths"].tolist()
        if "successes" in history:  # the env reports is_success (MA Highway)
            eval_cb.evaluations_successes = history["successes"].tolist()
        if args.select_by == "return":
            eval_cb.best_mean_reward = float(np.max(np.mean(history["results"], axis=1)))
    start, resumed_from_step = time.time(), int(model.num_timesteps)
    remaining = args.steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=[eval_cb, _Checkpoint(args.eval_freq, workdir)], reset_num_timesteps=False)
    wall = time.time() - start

    best = FastSAC.load(workdir / "best_model.zip") if (workdir / "best_model.zip").exists() else model
    successes: list[bool] = []

    def _record_success(locals_: dict, _globals: dict) -> None:
        info = locals_["info"]
        if locals_["done"] and "is_success" in info:
            successes.append(bool(info["is_success"]))

    final_env: gym.Env | VecNormalize = make_env()
    normalizer = None
    if args.normalize_obs:
        if best is model:  # no evaluation has saved a best model: the statistics of now
            normalizer = VecNormalize(DummyVecEnv([make_env]), norm_obs=True, norm_reward=False, training=False)
            normalizer.obs_rms = model.get_vec_normalize_env().obs_rms.copy()
        else:
            normalizer = VecNormalize.load(str(workdir / "best_vecnormalize.pkl"), DummyVecEnv([make_env]))
            normalizer.training = False
        final_env = normalizer
    returns, _ = evaluate_policy(
        best,
        final_env,
        n_eval_episodes=args.final_episodes,
        deterministic=True,
        return_episode_rewards=True,
        callback=_record_success,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    export_sac_actor(best, out / f"{name}.npz", obs_normalizer=normalizer)
    record = {
        "env": args.env,
        "env_kwargs": args.env_kwargs,
        "seed": args.seed,
        "steps_trained": int(model.num_timesteps),
        "resumed_from_step": resumed_from_step,  # 0: this command trained from scratch
        "algo": "FastSAC (SB3 SAC's update)",
        "sac_hyperparameters": {"source": "rl_zoo3 2.9 hyperparams/sac.yml", **hyper},
        # The scripted driver's episodes put in the replay buffer before training (--demonstrations).
        "demonstrations": json.loads((workdir / "demonstrations.json").read_text())
        if (workdir / "demonstrations.json").exists()
        else None,
        "normalize_obs": bool(args.normalize_obs),
        "selected_by": args.select_by,  # the evaluation that chose the exported model (--select-by)
        "best_model": json.loads((workdir / "best_model.json").read_text())
        if args.select_by == "success" and (workdir / "best_model.json").exists()
        else None,
        "eval_return_mean": float(np.mean(returns)),
        "eval_return_std": float(np.std(returns)),
        "eval_episodes": args.final_episodes,
        "eval_returns": [float(r) for r in returns],
        # Share of evaluation episodes that ended in success, where the env reports ``is_success``.
        "eval_success_rate": float(np.mean(successes)) if successes else None,
        "command": "python -m sb3_teampref.humans.train_oracle " + " ".join(argv if argv is not None else sys.argv[1:]),
        "wall_seconds_this_run": round(wall, 1) if remaining > 0 else None,  # None: export only, no training
        "torch_threads": args.threads,
        "host_cpus": os.cpu_count(),
    }
    (out / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))


if __name__ == "__main__":
    main()
