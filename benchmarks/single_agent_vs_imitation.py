"""Benchmark (issue 41, item 2): single-agent PEBBLE here vs imitation 1.0.1 vs SAC on the true reward.

Three arms on HalfCheetah, the same synthetic labels, the same SAC, each run in its own
process with one torch thread:

* ``pebble``: this package's :class:`~sb3_teampref.TeamPbrlSAC` on ``HalfCheetah-v5`` with no
  teammate (``method="pebble"``, the rational ``"oracle"`` teacher, the ``"disagreement"``
  sampler), in this venv.
* ``imitation``: imitation 1.0.1's ``PreferenceComparisons`` training SB3 2.2.1's SAC through its
  ``AgentTrainer`` (a ``RewardVecEnvWrapper`` puts the learned reward in place of the env's), run
  by this same file under the Python of a virtual environment of its own (``--imitation-venv``),
  since imitation pins SB3 2.2.1 and Gymnasium 0.29.
* ``sac``: SB3 SAC on the env's true reward, in this venv: the reference return.

By default: 100 000 env steps, seeds 0, 1, 2, and the package's MuJoCo label budget for a
100k run (``PBRL_DEFAULTS["mujoco"]``: 14 queries every 10 000 steps from step 6 000, 10
sessions, **140 labels**). Each run reports the mean true return of its final policy over
20 deterministic episodes, its steps/s over the whole training call and its training steps/s
(after the 1 000 random seed steps, the definition of ``sac_speed.py``); labels, feedback
sessions and the versions it ran under.

**The env.** Gymnasium 0.29, the newest imitation 1.0.1 installs with, has ``HalfCheetah-v4``
but not ``v5`` (added in Gymnasium 1.0), so the imitation arm runs ``HalfCheetah-v4``. For
HalfCheetah the two are one MDP: v5 changed only the API (``xml_file``, ``frame_skip`` and
``default_camera_config`` arguments, a non-empty reset ``info``, ``info["reward_run"]`` renamed
``info["reward_forward"]``; Gymnasium's version history), not the model, the 17-d observation,
the reward (forward velocity - 0.1 x control cost), the reset noise (0.1) or the 1 000-step
horizon. ``--check-dynamics`` shows it: the same seed and actions give the same observations
and rewards in both venvs (``<name>_runs/dynamics_check.json``). ``--env HalfCheetah-v4`` runs
every arm on v4.

**The settings, mapped** (docs/guide/single_agent.md has the full table):

==========================  ===============================================  ==========================================
this package (PEBBLE)       imitation 1.0.1, as set here                     difference left
==========================  ===============================================  ==========================================
``segment_length`` 50       ``fragment_length=50``                           none
``queries_per_session`` 14  ``query_schedule="constant"``,                   imitation's rounds are at agent steps 0,
sessions at 6 000, then     ``initial_comparison_frac`` = one session's      10 000, ..., 90 000 (``num_iterations``
every 10 000 steps          share, ``num_iterations`` = sessions - 1,        9, ``total_timesteps`` 90 000: it trains
                            ``total_timesteps`` = steps x (sessions - 1) /   the agent ``num_iterations + 1`` times),
                            sessions: 14 labels per round, 10 rounds         PEBBLE's at 6 000, ..., 96 000
``learning_starts`` 1 000   SAC ``learning_starts=1000``                     none
``unsupervised_steps``      none                                             no state-entropy pre-training, no
5 000, critic reset                                                          critic reset in imitation
relabelling of SAC's        none: the reward of a transition is the one      imitation's issue #458
buffer after each session   ``RewardVecEnvWrapper`` gave when it was stored
``query_window`` (the last  ``transition_oversampling`` = the round's steps  imitation draws only from the episodes
100 episodes)               / (2 x pairs x 50): every episode since the      since its last round (10, not up to
                            last round; round 0 rolls out 10 000 extra       100); its round 0 labels rollouts of the
                            steps of the untrained SAC policy                untrained (stochastic) SAC actor, not of
                                                                             SAC's random seed actions
``query_sampler``           ``ActiveSelectionFragmenter(                     the first round is uniform
"disagreement", 10          uncertainty_on="probability",                    (``RandomFragmenter``), as PEBBLE's first
candidates per query kept,  fragment_sample_factor=10)``: the members'       session, through a 10-line
std of P                    variance of P ranks as their std                 ``Fragmenter`` that switches after one call
``teacher="oracle"``        ``SyntheticGatherer(temperature=0)``             ties: 0.5 there, a coin flip here (none
(rational)                                                                   happen with HalfCheetah's real returns)
``ensemble_size`` 3,        ``RewardEnsemble`` of 3 ``BasicRewardNet(        imitation trains each member on a
3 x 256 LeakyReLU, tanh     hid_sizes=(256,) * 3, activation=LeakyReLU)``    bootstrap resample of the labels
output, on (s, a)           on (s, a), a ``Tanh`` appended to each ``mlp``   (bagging), this package on a shuffle of
                                                                             all of them
Adam 3e-4, batch 128,       ``EnsembleTrainer(lr=3e-4, batch_size=128,       AdamW (weight decay 0.01) there; all 50
50 epochs, stop at 0.97     epochs=50)``, ``initial_epoch_multiplier=1``     epochs there, an early stop here
training accuracy
SAC on the ensemble's       ``AgentTrainer`` on the ensemble (its mean)      none (both unnormalised, no offset on
mean reward                                                                  HalfCheetah)
``TeamPbrlSAC``'s SAC:      SB3 2.2.1 ``SAC("MlpPolicy")``, SB3's            FastSAC is SB3 SAC's update computed
FastSAC, SB3's defaults     defaults                                         faster (docs/guide/deviations.md)
==========================  ===============================================  ==========================================

The ``sac`` arm is SB3 2.9's ``SAC("MlpPolicy", learning_starts=1000)``. CleanRLHF's PEBBLE is
no arm: it is on no package registry (PyPI has ``cleanrl`` 1.2.0, CleanRL's RL algorithms without
PbRL, and no CleanRLHF), and this machine reaches nothing but the registries.

Runs are spread as the lead likes: each finished run is written at once to
``benchmarks/results/<name>_runs/<arm>_seed<N>.json`` (a crash loses nothing finished), a run
already there is skipped (``--rerun`` redoes it), and the JSON and PNG are merged anew from
every run there after each run. A run folder holds runs of one set of settings: other settings
need another ``--name``. ``--jobs 2`` runs two at once, side by side; steps/s measured in
different sessions are only as comparable as the machine's load was (each run records its load
averages).

Usage::

    # once: imitation's venv (CPU torch), then the same-MDP check of HalfCheetah v4 and v5
    python benchmarks/single_agent_vs_imitation.py --setup-imitation /work/imitation_venv
    python benchmarks/single_agent_vs_imitation.py --check-dynamics --imitation-venv /work/imitation_venv
    # the benchmark, all at once (9 runs) or arm by arm, seed by seed; about 30, 60 and 35 minutes
    # per 100k run of pebble, imitation and sac on an idle core (the smoke's steps per CPU second)
    python benchmarks/single_agent_vs_imitation.py --imitation-venv /work/imitation_venv --jobs 2
    python benchmarks/single_agent_vs_imitation.py --arms imitation --seeds 0 --imitation-venv /work/imitation_venv
    # merge the finished runs into the JSON and PNG only
    python benchmarks/single_agent_vs_imitation.py --report
    # smoke: 6 000 steps, 3 sessions of 5 labels, 2 evaluation episodes, 1 seed
    python benchmarks/single_agent_vs_imitation.py --name single_agent_vs_imitation_smoke --seeds 0 \
        --steps 6000 --feedback-freq 2000 --unsupervised-steps 1000 --queries-per-session 5 \
        --eval-episodes 2 --imitation-venv /work/imitation_venv

Writes ``benchmarks/results/<name>.json`` and ``.png`` (``--name`` defaults to
``single_agent_vs_imitation``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results"
ARMS = ("pebble", "imitation", "sac")
LABELS = {
    "pebble": "TeamPbrlSAC, PEBBLE (preferences)",
    "imitation": "imitation 1.0.1 PreferenceComparisons + SAC",
    "sac": "SB3 SAC (true reward)",
}
COLORS = {"pebble": "tab:blue", "imitation": "tab:red", "sac": "tab:orange"}
#: The env each arm runs, per ``--env``: imitation's Gymnasium 0.29 has no v5 (the docstring).
ENVS = {
    "HalfCheetah-v5": {"pebble": "HalfCheetah-v5", "imitation": "HalfCheetah-v4", "sac": "HalfCheetah-v5"},
    "HalfCheetah-v4": dict.fromkeys(ARMS, "HalfCheetah-v4"),
}
#: What ``--setup-imitation`` installs: imitation 1.0.1 and what it pins (SB3 2.2.1, Gymnasium
#: 0.29), MuJoCo's bindings for Gymnasium's MuJoCo envs, and torch 2.13.0, the CPU wheel here.
IMITATION_REQUIREMENTS = ["imitation==1.0.1", "gymnasium[mujoco]==0.29.1", "torch==2.13.0"]
#: The issue's targets: PEBBLE's return >= imitation's, >= 0.9 x SAC's; its training steps/s >= 1.5 x imitation's.
TARGETS = {"return_vs_imitation": 1.0, "return_vs_sac": 0.9, "training_steps_per_second_vs_imitation": 1.5}
#: The settings a run folder holds one of (a run's ``settings``).
SETTING_KEYS = (
    "env",
    "steps",
    "learning_starts",
    "segment_length",
    "feedback_freq",
    "queries_per_session",
    "unsupervised_steps",
    "max_labels",
    "eval_episodes",
)

__all__ = ["imitation_schedule", "main", "merge", "settings_from"]


# ---------------------------------------------------------------------- the settings
def settings_from(args: argparse.Namespace) -> dict[str, Any]:
    """The run settings of ``args``, with PEBBLE's sessions and imitation's matching schedule.

    :raises ValueError: naming the setting that makes no benchmark: fewer than two feedback
        sessions, or steps that imitation's equal rounds cannot split.
    """
    from sb3_teampref.algorithms.pbrl_config import PBRL_DEFAULTS
    from sb3_teampref.experiments.cost import session_steps

    schedule = dict(PBRL_DEFAULTS["mujoco"])
    for key in ("segment_length", "feedback_freq", "queries_per_session", "unsupervised_steps"):
        if getattr(args, key) is not None:
            schedule[key] = getattr(args, key)
    settings = {"env": args.env, "steps": args.steps, "learning_starts": args.learning_starts, **schedule}
    settings["eval_episodes"] = args.eval_episodes
    settings = {key: settings[key] for key in SETTING_KEYS}
    sessions = session_steps(
        args.steps,
        args.learning_starts,
        schedule["unsupervised_steps"],
        schedule["feedback_freq"],
        schedule["queries_per_session"],
        schedule["max_labels"],
    )
    settings["pebble_sessions"] = [list(s) for s in sessions]
    settings["labels"] = sessions[-1][1] if sessions else 0
    settings["imitation"] = imitation_schedule(args.steps, [labels for _, labels in sessions], schedule)
    return settings


def imitation_schedule(steps: int, labels_after: list[int], schedule: dict[str, int]) -> dict[str, Any]:
    """imitation's ``PreferenceComparisons`` arguments for PEBBLE's sessions.

    One imitation round per PEBBLE session, the same labels in each, rounds ``steps / sessions``
    agent steps apart. ``PreferenceComparisons.train`` runs ``num_iterations + 1`` rounds (one
    at step 0) and trains the agent ``total_timesteps // num_iterations`` steps after each, so
    ``total_timesteps = steps x (sessions - 1) / sessions`` trains it ``steps`` steps.

    :param steps: the agent's env steps.
    :param labels_after: PEBBLE's labels after each session (:func:`session_steps`).
    :param schedule: PEBBLE's schedule (``segment_length`` is read).
    :raises ValueError: naming the bad value.
    """
    rounds = len(labels_after)
    if rounds < 2:
        raise ValueError(
            f"--steps {steps} holds {rounds} feedback session(s); imitation's schedule needs at least 2: "
            "give more --steps or a smaller --feedback-freq / --unsupervised-steps"
        )
    if steps % rounds:
        raise ValueError(
            f"--steps {steps} is no multiple of its {rounds} feedback sessions: imitation's rounds are "
            f"equal, give a multiple of {rounds}"
        )
    per_round = [b - a for a, b in zip([0, *labels_after], labels_after, strict=False)]
    total, first = labels_after[-1], per_round[0]
    round_steps = steps // rounds
    length = schedule["segment_length"]
    return {
        "num_iterations": rounds - 1,
        "total_timesteps": round_steps * (rounds - 1),
        "total_comparisons": total,
        # int(total * frac) is the first round's labels, rounding aside
        "initial_comparison_frac": (first + 0.5) / total,
        "query_schedule": "constant",
        "labels_per_round": per_round,
        "round_steps": round_steps,
        "fragment_length": length,
        # every step of the last round: ceil(oversampling x 2 x pairs x length) == round_steps
        "transition_oversampling": (round_steps - 0.5) / (2 * max(per_round[1:] or [first]) * length),
        "initial_epoch_multiplier": 1.0,
        "fragment_sample_factor": 10,
        "uncertainty_on": "probability",
        "ensemble_size": 3,
        "hid_sizes": [256, 256, 256],
        "lr": 3e-4,
        "batch_size": 128,
        "epochs": 50,
    }


# ---------------------------------------------------------------------- one run (a worker process)
def _versions(names: list[str]) -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def _clock(learning_starts: int):
    """A callback that keeps the wall time at which the agent's step count reached ``learning_starts``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.train_start: float | None = None

        def _on_step(self) -> bool:
            if self.num_timesteps == learning_starts:
                self.train_start = time.perf_counter()
            return True

    return Clock()


def run_pebble(settings: dict[str, Any], seed: int) -> dict[str, Any]:
    """TeamPbrlSAC, PEBBLE, no teammate, on the true-reward-blind env; its final evaluation."""
    import dataclasses

    import torch as th

    from sb3_teampref import TeamPbrlSAC

    th.set_num_threads(1)
    model = TeamPbrlSAC(
        ENVS[settings["env"]]["pebble"],
        method="pebble",
        teacher="oracle",
        query_sampler="disagreement",
        seed=seed,
        learning_starts=settings["learning_starts"],
        **{key: settings[key] for key in ("segment_length", "feedback_freq", "queries_per_session", "unsupervised_steps")},
        max_labels=settings["max_labels"],
    )
    clock = _clock(settings["learning_starts"])
    start, cpu_start = time.perf_counter(), time.process_time()
    model.learn(settings["steps"], callback=clock)
    end, cpu_seconds = time.perf_counter(), time.process_time() - cpu_start
    eval_start = time.perf_counter()
    mean, std = model.evaluate_team(n_eval_episodes=settings["eval_episodes"], deterministic=True)
    return {
        "env_run": ENVS[settings["env"]]["pebble"],
        "agent_steps": int(model.num_timesteps),
        "env_steps": int(model.num_timesteps),
        "seconds": end - start,
        "cpu_seconds": cpu_seconds,
        "train_start": clock.train_start - start,
        "labels": int(model.preferences.n_labelled),
        "feedback_sessions": int(model.feedback_sessions),
        "feedback_seconds": float(model.feedback_seconds),
        "return_mean": mean,
        "return_std": std,
        "eval_seconds": time.perf_counter() - eval_start,
        "config": {k: v for k, v in dataclasses.asdict(model.config).items() if isinstance(v, (int, float, str, bool))},
        "versions": _versions(["sb3-teampref", "stable-baselines3", "gymnasium", "mujoco", "torch", "numpy"]),
    }


def run_sac(settings: dict[str, Any], seed: int) -> dict[str, Any]:
    """SB3 SAC on the env's true reward; its final evaluation."""
    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC

    th.set_num_threads(1)
    env_id = ENVS[settings["env"]]["sac"]
    model = SAC("MlpPolicy", gym.make(env_id), seed=seed, learning_starts=settings["learning_starts"])
    clock = _clock(settings["learning_starts"])
    start, cpu_start = time.perf_counter(), time.process_time()
    model.learn(settings["steps"], callback=clock)
    end, cpu_seconds = time.perf_counter(), time.process_time() - cpu_start
    eval_start = time.perf_counter()
    mean, std, returns = _evaluate(model, env_id, seed, settings["eval_episodes"])
    return {
        "env_run": env_id,
        "agent_steps": int(model.num_timesteps),
        "env_steps": int(model.num_timesteps),
        "seconds": end - start,
        "cpu_seconds": cpu_seconds,
        "train_start": clock.train_start - start,
        "return_mean": mean,
        "return_std": std,
        "returns": returns,
        "eval_seconds": time.perf_counter() - eval_start,
        "versions": _versions(["stable-baselines3", "gymnasium", "mujoco", "torch", "numpy"]),
    }


def _evaluate(model, env_id: str, seed: int, episodes: int) -> tuple[float, float, list[float]]:
    """The true return of ``model``'s deterministic policy over ``episodes`` episodes of a fresh env."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
    env.seed(10_000 + seed)
    returns, _ = evaluate_policy(model, env, n_eval_episodes=episodes, deterministic=True, return_episode_rewards=True)
    env.close()
    return float(np.mean(returns)), float(np.std(returns)), [float(r) for r in returns]


def run_imitation(settings: dict[str, Any], seed: int) -> dict[str, Any]:
    """imitation 1.0.1's ``PreferenceComparisons`` with SB3 SAC, set as the module docstring maps
    it; runs under imitation's own venv; its final evaluation."""
    import gymnasium as gym
    import numpy as np
    import torch as th
    from imitation.algorithms import preference_comparisons as pc
    from imitation.rewards.reward_nets import BasicRewardNet, RewardEnsemble
    from imitation.util import logger as imit_logger
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv
    from torch import nn

    th.set_num_threads(1)
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    plan = settings["imitation"]
    env_id = ENVS[settings["env"]]["imitation"]
    counted = {"env_steps": 0, "agent_seconds": 0.0}

    class CountSteps(gym.Wrapper):
        """Counts every env step, the agent's and imitation's own rollouts alike."""

        def step(self, action):
            counted["env_steps"] += 1
            return self.env.step(action)

    venv = DummyVecEnv([lambda: Monitor(CountSteps(gym.make(env_id)))])
    venv.seed(seed)
    members = []
    for _ in range(plan["ensemble_size"]):
        member = BasicRewardNet(
            venv.observation_space, venv.action_space, hid_sizes=tuple(plan["hid_sizes"]), activation=nn.LeakyReLU
        )
        member.mlp.add_module("tanh", nn.Tanh())  # PEBBLE's bounded reward; BasicRewardNet has no output activation
        members.append(member)
    reward_net = RewardEnsemble(venv.observation_space, venv.action_space, members)
    preference_model = pc.PreferenceModel(reward_net)
    reward_trainer = pc.EnsembleTrainer(
        preference_model,
        pc.CrossEntropyRewardLoss(),
        rng=rng,
        batch_size=plan["batch_size"],
        epochs=plan["epochs"],
        lr=plan["lr"],
    )

    class FirstRoundUniform(pc.Fragmenter):
        """Uniform pairs in the first round (PEBBLE's first session), active selection after."""

        def __init__(self, first: pc.Fragmenter, then: pc.Fragmenter):
            super().__init__()
            self.first, self.then, self.calls = first, then, 0

        def __call__(self, trajectories, fragment_length, num_pairs):
            self.calls += 1
            fragmenter = self.first if self.calls == 1 else self.then
            fragmenter.logger = self.logger
            return fragmenter(trajectories, fragment_length, num_pairs)

    uniform = pc.RandomFragmenter(rng=rng, warning_threshold=0)
    active = pc.ActiveSelectionFragmenter(
        preference_model,
        pc.RandomFragmenter(rng=rng, warning_threshold=0),
        fragment_sample_factor=plan["fragment_sample_factor"],
        uncertainty_on=plan["uncertainty_on"],
    )
    clock = _clock(settings["learning_starts"])

    class ClockedAgentTrainer(pc.AgentTrainer):
        """``AgentTrainer.train`` with the clock beside its log callback."""

        def train(self, steps: int, **kwargs: Any) -> None:
            if self.buffering_wrapper.n_transitions:
                raise RuntimeError(f"{self.buffering_wrapper.n_transitions} transitions left in the buffer")
            callback = CallbackList([self.log_callback, clock])
            learn_start = time.perf_counter()
            self.algorithm.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback, **kwargs)
            counted["agent_seconds"] += time.perf_counter() - learn_start

    agent = SAC("MlpPolicy", venv, seed=seed, learning_starts=settings["learning_starts"])
    logger = imit_logger.configure(folder=None, format_strs=[])
    generator = ClockedAgentTrainer(agent, reward_net, venv, rng=rng, exploration_frac=0.0, custom_logger=logger)
    algorithm = pc.PreferenceComparisons(
        generator,
        reward_net,
        num_iterations=plan["num_iterations"],
        fragmenter=FirstRoundUniform(uniform, active),
        preference_gatherer=pc.SyntheticGatherer(temperature=0, rng=rng),
        reward_trainer=reward_trainer,
        fragment_length=plan["fragment_length"],
        transition_oversampling=plan["transition_oversampling"],
        initial_comparison_frac=plan["initial_comparison_frac"],
        initial_epoch_multiplier=plan["initial_epoch_multiplier"],
        query_schedule=plan["query_schedule"],
        custom_logger=logger,
    )
    start, cpu_start = time.perf_counter(), time.process_time()
    stats = algorithm.train(total_timesteps=plan["total_timesteps"], total_comparisons=plan["total_comparisons"])
    end, cpu_seconds = time.perf_counter(), time.process_time() - cpu_start
    env_steps = counted["env_steps"]
    eval_start = time.perf_counter()
    mean, std, returns = _evaluate(agent, env_id, seed, settings["eval_episodes"])
    return {
        "env_run": env_id,
        "agent_steps": int(agent.num_timesteps),
        "env_steps": env_steps,
        "extra_env_steps": env_steps - int(agent.num_timesteps),
        "seconds": end - start,
        "cpu_seconds": cpu_seconds,
        "train_start": clock.train_start - start,
        "labels": len(algorithm.dataset),
        "feedback_sessions": algorithm._iteration,
        # the rounds' rollouts, pairs, labels and reward training: the time outside SAC's learn()
        "feedback_seconds": end - start - counted["agent_seconds"],
        "reward_accuracy": float(stats["reward_accuracy"]),
        "return_mean": mean,
        "return_std": std,
        "returns": returns,
        "eval_seconds": time.perf_counter() - eval_start,
        "versions": _versions(["imitation", "stable-baselines3", "gymnasium", "mujoco", "torch", "numpy"]),
    }


RUNNERS = {"pebble": run_pebble, "imitation": run_imitation, "sac": run_sac}


def run_one(arm: str, seed: int, settings: dict[str, Any]) -> dict[str, Any]:
    """One arm's run, timed; the record written to its file."""
    load_before = os.getloadavg()
    result = RUNNERS[arm](settings, seed)
    steps, starts = result["agent_steps"], settings["learning_starts"]
    return {
        "arm": arm,
        "seed": seed,
        "settings": {key: settings[key] for key in SETTING_KEYS},
        **result,
        "steps_per_second": steps / result["seconds"],
        "training_steps_per_second": (steps - starts) / (result["seconds"] - result["train_start"]),
        # the rate on a core of its own: a loaded machine lowers steps/s, not steps per CPU second
        "steps_per_cpu_second": steps / result["cpu_seconds"],
        "torch_threads": 1,
        "cpu_count": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def rollout(env_id: str, steps: int) -> dict[str, list]:
    """Observations and rewards of ``env_id`` from ``reset(seed=0)`` under fixed uniform actions."""
    import gymnasium as gym
    import numpy as np

    env = gym.make(env_id)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, *env.action_space.shape))
    obs, _ = env.reset(seed=0)
    observations, rewards = [obs.tolist()], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action.astype(env.action_space.dtype))
        observations.append(obs.tolist())
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return {"env": env_id, "observations": observations, "rewards": rewards, "versions": _versions(["gymnasium", "mujoco"])}


# ---------------------------------------------------------------------- the driver
def _python(venv: Path) -> Path:
    return venv / "bin" / "python"


def _check_imitation_venv(venv: str | None, parser: argparse.ArgumentParser) -> Path:
    """The venv's Python if it imports imitation; else a parser error naming the venv."""
    if venv is None:
        parser.error("the imitation arm needs --imitation-venv PATH (make one with --setup-imitation PATH)")
    python = _python(Path(venv))
    if not python.exists():
        parser.error(f"--imitation-venv {venv}: no {python}; make the venv with --setup-imitation {venv}")
    probe = subprocess.run([str(python), "-c", "import imitation, stable_baselines3, gymnasium, mujoco"], capture_output=True)
    if probe.returncode:
        parser.error(f"--imitation-venv {venv}: its Python cannot import imitation: {probe.stderr.decode().strip()[-300:]}")
    return python


def setup_imitation(venv: Path) -> dict[str, str]:
    """Create ``venv`` with ``python -m venv`` and install :data:`IMITATION_REQUIREMENTS`; return its versions."""
    import mujoco

    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = str(_python(venv))
    subprocess.run([python, "-m", "pip", "install", "--upgrade", "pip"], check=True)
    # the bindings this venv runs HalfCheetah with, so that both venvs step the same MuJoCo
    subprocess.run([python, "-m", "pip", "install", *IMITATION_REQUIREMENTS, f"mujoco=={mujoco.__version__}"], check=True)
    code = (
        "import json, torch, imitation, gymnasium as gym; gym.make('HalfCheetah-v4').reset(seed=0); "
        "from importlib import metadata as m; "
        "print(json.dumps({n: m.version(n) for n in ('imitation', 'stable-baselines3', 'gymnasium', 'mujoco', 'torch', "
        "'numpy')} | {'torch_cuda': str(torch.version.cuda)}))"
    )
    versions = json.loads(subprocess.run([python, "-c", code], check=True, capture_output=True, text=True).stdout)
    if versions["torch_cuda"] != "None":
        print(f"warning: {venv}'s torch is a CUDA build ({versions['torch_cuda']}); the benchmark uses the CPU alone")
    return versions


def check_dynamics(imitation_python: Path, env: str, runs: Path) -> dict[str, Any]:
    """Step imitation's env (its venv) and this venv's under the same seed and actions; compare."""
    import numpy as np

    steps = 1000
    ours = rollout(ENVS[env]["pebble"], steps)
    code = f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
    code += f"import single_agent_vs_imitation as b; print(json.dumps(b.rollout({ENVS[env]['imitation']!r}, {steps})))"
    out = subprocess.run([str(imitation_python), "-c", code], check=True, capture_output=True, text=True, env=_clean_env())
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    record = {
        "envs": [ours["env"], theirs["env"]],
        "steps": len(ours["rewards"]),
        "max_abs_observation_difference": float(np.max(np.abs(np.array(ours["observations"]) - theirs["observations"]))),
        "max_abs_reward_difference": float(np.max(np.abs(np.array(ours["rewards"]) - theirs["rewards"]))),
        "return": [sum(ours["rewards"]), sum(theirs["rewards"])],
        "versions": [ours["versions"], theirs["versions"]],
    }
    runs.mkdir(parents=True, exist_ok=True)
    (runs / "dynamics_check.json").write_text(json.dumps(record, indent=2) + "\n")
    return record


def _clean_env() -> dict[str, str]:
    """This process's environment for imitation's Python: one thread, none of this venv's paths."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return {**env, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "TQDM_DISABLE": "1"}  # no bar per member and round


def _run_file(runs: Path, arm: str, seed: int) -> Path:
    return runs / f"{arm}_seed{seed}.json"


def load_runs(runs: Path, settings: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The finished runs in ``runs``; with ``settings``, a ``SystemExit`` naming any run of others."""
    out = []
    for path in sorted(runs.glob("*_seed*.json")):
        run = json.loads(path.read_text())
        if settings is not None:
            theirs = run["settings"]
            diff = {k: (theirs.get(k), settings[k]) for k in SETTING_KEYS if theirs.get(k) != settings[k]}
            if diff:
                raise SystemExit(
                    f"{path} ran other settings ({', '.join(f'{k}: {a} there, {b} here' for k, (a, b) in diff.items())}): "
                    "give another --name for these settings"
                )
        out.append(run)
    return out


def merge(runs: list[dict[str, Any]], settings: dict[str, Any] | None) -> dict[str, Any]:
    """The per-arm summary of ``runs`` and PEBBLE's ratios against the issue's targets."""
    import numpy as np

    arms: dict[str, Any] = {}
    for arm in ARMS:
        rows = sorted((r for r in runs if r["arm"] == arm), key=lambda r: r["seed"])
        if not rows:
            continue
        returns = [r["return_mean"] for r in rows]
        arms[arm] = {
            "label": LABELS[arm],
            "env_run": rows[0]["env_run"],
            "seeds": [r["seed"] for r in rows],
            "final_returns": returns,
            "final_return_mean": float(np.mean(returns)),
            "final_return_std": float(np.std(returns)),
            "steps_per_second_mean": float(np.mean([r["steps_per_second"] for r in rows])),
            "training_steps_per_second_mean": float(np.mean([r["training_steps_per_second"] for r in rows])),
            "steps_per_cpu_second_mean": float(np.mean([r["steps_per_cpu_second"] for r in rows])),
            "labels": [r.get("labels", 0) for r in rows],
            "train_seconds": [r["seconds"] for r in rows],
            "cpu_seconds": [r["cpu_seconds"] for r in rows],
            "feedback_seconds": [r.get("feedback_seconds", 0.0) for r in rows],
        }
    ratios: dict[str, Any] = {}
    if "pebble" in arms:
        pebble = arms["pebble"]
        for other, key, field in (
            ("imitation", "return_vs_imitation", "final_return_mean"),
            ("sac", "return_vs_sac", "final_return_mean"),
            ("imitation", "training_steps_per_second_vs_imitation", "training_steps_per_second_mean"),
        ):
            if other in arms:
                ours, theirs = pebble[field], arms[other][field]
                # a ratio of returns means nothing below zero (a short run's); the target still reads
                value = ours / theirs if theirs > 0 else None
                ratios[key] = {"value": value, "target": TARGETS[key], "met": bool(ours >= TARGETS[key] * theirs)}
    return {
        "settings": settings,
        "arms": arms,
        "ratios": ratios,
        "note": (
            "Each run in its own process, one torch thread; steps/s of runs made at different times are only as "
            "comparable as the machine's load was (each run's load_average_before/after). Returns: the final "
            "policy's mean true return over eval_episodes deterministic episodes."
        ),
        "runs": runs,
    }


def plot(record: dict[str, Any], name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arms = record["arms"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, (arm, row) in enumerate(arms.items()):
        ax1.bar(i, row["final_return_mean"], yerr=row["final_return_std"], color=COLORS[arm], alpha=0.6, capsize=4)
        ax1.scatter([i] * len(row["final_returns"]), row["final_returns"], color="black", s=12, zorder=3)
        ax2.bar(i, row["training_steps_per_second_mean"], color=COLORS[arm], alpha=0.8)
    names = [f"{LABELS[a]}\n{row['env_run']}, {len(row['seeds'])} seed(s)" for a, row in arms.items()]
    settings = record["settings"] or {}
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(arms)), names, fontsize=7)
    ax1.set_ylabel(f"final true return ({settings.get('eval_episodes', '?')} deterministic episodes)")
    ax1.set_title(f"{settings.get('steps', '?')} steps, {settings.get('labels', '?')} labels (preference arms)")
    ax2.set_ylabel("training env steps / s (1 torch thread)")
    ax2.set_title("training speed, after the seed steps")
    fig.tight_layout()
    fig.savefig(RESULTS / f"{name}.png", dpi=120)
    plt.close(fig)


def write_report(runs_dir: Path, name: str, settings: dict[str, Any] | None) -> dict[str, Any]:
    """Merge the finished runs of ``runs_dir`` into ``<name>.json`` and ``.png``."""
    runs = load_runs(runs_dir)
    if settings is None and runs:
        settings = {k: runs[0]["settings"][k] for k in SETTING_KEYS}
    record = merge(runs, settings)
    check = runs_dir / "dynamics_check.json"
    if check.exists():
        record["dynamics_check"] = json.loads(check.read_text())
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    if record["arms"]:
        plot(record, name)
    return record


def _print_table(record: dict[str, Any]) -> None:
    print("| arm | env | seeds | final return | steps/s | training steps/s | steps/CPU s | labels |")
    print("|---|---|---|---|---|---|---|---|")
    for arm, row in record["arms"].items():
        print(
            f"| {LABELS[arm]} | {row['env_run']} | {len(row['seeds'])} | {row['final_return_mean']:.1f} "
            f"+/- {row['final_return_std']:.1f} | {row['steps_per_second_mean']:.1f} | "
            f"{row['training_steps_per_second_mean']:.1f} | {row['steps_per_cpu_second_mean']:.1f} | {row['labels']} |"
        )
    for key, ratio in record["ratios"].items():
        value = "n/a (the other arm's is not positive)" if ratio["value"] is None else f"{ratio['value']:.2f}"
        print(f"{key}: {value} (target >= {ratio['target']}, {'met' if ratio['met'] else 'not met'})")


def _launch(arm: str, seed: int, settings: dict[str, Any], path: Path, imitation_python: Path | None) -> subprocess.Popen:
    python = str(imitation_python) if arm == "imitation" else sys.executable
    env = _clean_env() if arm == "imitation" else {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [python, __file__, "--run", arm, "--seed", str(seed), "--settings", json.dumps(settings), "--out", str(path)]
    return subprocess.Popen(cmd, env=env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arms", nargs="+", default=list(ARMS), help=f"arms to run, of {list(ARMS)} (default: all)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="seeds (default 0 1 2)")
    parser.add_argument("--env", default="HalfCheetah-v5", help=f"one of {list(ENVS)} (default HalfCheetah-v5)")
    parser.add_argument("--steps", type=int, default=100_000, help="agent env steps per run (default 100000)")
    parser.add_argument("--learning-starts", type=int, default=1000, help="SAC's random seed steps (default 1000)")
    parser.add_argument("--segment-length", type=int, help="steps per segment (default: PBRL_DEFAULTS['mujoco'], 50)")
    parser.add_argument("--feedback-freq", type=int, help="steps between sessions (default 10000)")
    parser.add_argument("--queries-per-session", type=int, help="labels per session (default 14)")
    parser.add_argument("--unsupervised-steps", type=int, help="PEBBLE's pre-training steps (default 5000)")
    parser.add_argument("--eval-episodes", type=int, default=20, help="deterministic episodes of the final policy")
    parser.add_argument("--imitation-venv", help="the venv of --setup-imitation (needed by the imitation arm)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at once, side by side (default 1)")
    parser.add_argument("--rerun", action="store_true", help="redo runs already in the run folder")
    parser.add_argument("--name", default="single_agent_vs_imitation", help="file stem under benchmarks/results")
    parser.add_argument("--report", action="store_true", help="only merge the finished runs into the JSON and PNG")
    parser.add_argument("--setup-imitation", metavar="PATH", help="create imitation's venv at PATH, then stop")
    parser.add_argument("--check-dynamics", action="store_true", help="compare the arms' envs step by step, then stop")
    parser.add_argument("--run", choices=ARMS, help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--settings", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()

    if args.run:  # a worker: one run, in whichever venv launched it
        result = run_one(args.run, args.seed, json.loads(args.settings))
        tmp = Path(args.out).with_suffix(".tmp")
        tmp.write_text(json.dumps(result, indent=2) + "\n")
        os.replace(tmp, args.out)
        return

    runs_dir = RESULTS / f"{args.name}_runs"
    if args.setup_imitation:
        target = Path(args.setup_imitation)
        if target.exists() and any(target.iterdir()):
            parser.error(f"--setup-imitation {target}: the folder exists and is not empty; give a new path")
        print(json.dumps(setup_imitation(target), indent=2))
        return
    if args.report:
        _print_table(write_report(runs_dir, args.name, None))
        return

    bad_arms = [arm for arm in args.arms if arm not in ARMS]
    if bad_arms:
        parser.error(f"--arms {bad_arms}: each is one of {list(ARMS)}")
    if args.env not in ENVS:
        parser.error(f"--env {args.env!r}: one of {list(ENVS)} (imitation's Gymnasium 0.29 has HalfCheetah up to v4)")
    for flag in ("steps", "learning_starts", "segment_length", "feedback_freq", "queries_per_session", "eval_episodes", "jobs"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            parser.error(f"--{flag.replace('_', '-')} must be a positive integer, got {value}")
    if args.unsupervised_steps is not None and args.unsupervised_steps < 0:
        parser.error(f"--unsupervised-steps must be a non-negative integer, got {args.unsupervised_steps}")
    if any(seed < 0 for seed in args.seeds):
        parser.error(f"--seeds {args.seeds}: seeds are non-negative integers")
    if args.steps <= args.learning_starts:
        parser.error(f"--steps {args.steps} must exceed --learning-starts {args.learning_starts}")
    try:
        settings = settings_from(args)
    except ValueError as error:
        parser.error(str(error))
    imitation_python = None
    if "imitation" in args.arms or args.check_dynamics:
        imitation_python = _check_imitation_venv(args.imitation_venv, parser)
    if args.check_dynamics:
        print(json.dumps(check_dynamics(imitation_python, args.env, runs_dir), indent=2))
        return
    load_runs(runs_dir, settings)  # runs of other settings stop us here, before any work

    todo = [(arm, seed) for seed in args.seeds for arm in args.arms]
    if not args.rerun:
        done = [(arm, seed) for arm, seed in todo if _run_file(runs_dir, arm, seed).exists()]
        if done:
            print(f"skipping {len(done)} finished run(s) in {runs_dir} (--rerun redoes them): {done}")
        todo = [run for run in todo if run not in done]
    runs_dir.mkdir(parents=True, exist_ok=True)
    print(
        f"{len(todo)} run(s), {args.jobs} at a time: {settings['labels']} labels in {len(settings['pebble_sessions'])} sessions"
    )
    running: list[tuple[subprocess.Popen, str, int, float]] = []
    failed = []
    while todo or running:
        while todo and len(running) < args.jobs:
            arm, seed = todo.pop(0)
            running.append(
                (_launch(arm, seed, settings, _run_file(runs_dir, arm, seed), imitation_python), arm, seed, time.time())
            )
        proc, arm, seed, started = running.pop(0)
        if proc.wait():
            failed.append((arm, seed))
            print(f"{arm} seed {seed} failed (exit {proc.returncode}) after {time.time() - started:.0f} s")
            continue
        print(f"{arm} seed {seed} done in {time.time() - started:.0f} s")
        write_report(runs_dir, args.name, settings)
    record = write_report(runs_dir, args.name, settings)
    _print_table(record)
    if failed:
        raise SystemExit(f"failed runs: {failed}")


if __name__ == "__main__":
    main()
