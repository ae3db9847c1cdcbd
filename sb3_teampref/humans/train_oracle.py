"""The pieces of a human oracle's training: a full-body SAC expert, exported as a human.

Appendix C.4 of the paper: the simulated human is a full-body SAC expert trained on the true
reward, restricted to the human's action dimensions. The command that trains and exports it,
``python -m sb3_teampref.humans.train_oracle`` (:mod:`sb3_teampref.cli.train_oracle`, where its
flags are documented), uses RL Zoo's tuned SAC values (:data:`ZOO_SAC`) and the pieces here:
room in the replay buffer for a resumed run (:func:`grow_replay_buffer`), the scripted driver's
demonstrations for the centralised MA Highway expert (:func:`add_demonstrations`), and the
callbacks that checkpoint the run and keep its best model.
"""

from __future__ import annotations

import json
import os
import runpy
from pathlib import Path

import gymnasium as gym
import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_teampref.common.moved import moved_names

__all__ = ["ZOO_SAC", "add_demonstrations", "grow_replay_buffer"]

# ``main`` moved to the CLI layer; ``sb3_teampref.humans.train_oracle.main`` gives the same
# function, imported by name on first use (a library module may not import the CLI layer).
__getattr__, __dir__ = moved_names(__name__, {"main": "sb3_teampref.cli.train_oracle"})

#: RL Zoo 2.9 hyperparams/sac.yml: MuJoCo envs use SB3 defaults with learning_starts=10000.
#: Swimmer additionally uses gamma=0.9999.
ZOO_SAC = {
    "HalfCheetah-v5": {"learning_starts": 10_000},
    "Hopper-v5": {"learning_starts": 10_000},
    "Walker2d-v5": {"learning_starts": 10_000},
    "Ant-v5": {"learning_starts": 10_000},
    "Swimmer-v5": {"learning_starts": 10_000, "gamma": 0.9999},
}


def grow_replay_buffer(buffer: ReplayBuffer, size: int) -> None:
    """Give ``buffer`` room for ``size`` transitions in all, keeping what it holds in order.

    The buffer is sized to the run (``--steps``); a run resumed with more steps would otherwise
    wrap around and overwrite its oldest transitions (the demonstrations first). Does nothing
    when it is already that large.
    """
    if size <= buffer.buffer_size:
        return
    if buffer.full:
        # Unroll the ring: oldest first.
        order = np.concatenate([np.arange(buffer.pos, buffer.buffer_size), np.arange(buffer.pos)])
        held = buffer.buffer_size
    else:
        order, held = np.arange(buffer.pos), buffer.pos
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        old = getattr(buffer, name, None)
        if old is None:
            continue
        new = np.zeros((size, *old.shape[1:]), dtype=old.dtype)
        new[:held] = old[order]
        setattr(buffer, name, new)
    buffer.buffer_size, buffer.pos, buffer.full = size, held, False


def add_demonstrations(model: OffPolicyAlgorithm, env: gym.Env, episodes: int, seed: int) -> dict:
    """Put ``episodes`` episodes of :class:`~sb3_teampref.humans.drivers.ScriptedTeamDriver`
    into ``model``'s replay buffer, as SB3's ``collect_rollouts`` would store them.

    For the centralised MA Highway expert: SAC learns off-policy from them, and from its own
    steps after them. A truncated episode's last transition is kept as a timeout (SB3's
    ``handle_timeout_termination``), not as a terminal state.

    :param model: a fresh model, e.g. a :class:`~sb3_teampref.FastSAC` (its replay buffer is
        filled, nothing else changes).
    :param env: an MA Highway base env of the model's spaces (``gym.make`` of
        ``sb3_teampref/HighwayOvertake*-v0``).
    :param episodes: how many episodes to drive.
    :param seed: the first episode's reset seed; episode ``i`` is reset with ``seed + i``.
    :return: ``episodes``, ``transitions`` and the driver's ``success_rate`` and ``return_mean``.
    """
    from sb3_teampref.humans.drivers import ScriptedTeamDriver

    driver = ScriptedTeamDriver.for_env(env.unwrapped)
    successes, returns, transitions = [], [], 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        driver.reset()
        total = 0.0
        while True:
            action = driver(env.unwrapped)
            next_obs, reward, terminated, truncated, info = env.step(action)
            timeout = bool(truncated and not terminated)
            model.replay_buffer.add(  # type: ignore[union-attr]
                obs[None],
                next_obs[None],
                action[None],
                np.array([reward], dtype=np.float32),
                np.array([terminated or truncated]),
                [{**info, "TimeLimit.truncated": timeout}],
            )
            obs, total, transitions = next_obs, total + float(reward), transitions + 1
            if terminated or truncated:
                break
        successes.append(bool(info.get("is_success", False)))
        returns.append(total)
    return {
        "episodes": episodes,
        "transitions": transitions,
        "driver": "ScriptedTeamDriver",
        "success_rate": float(np.mean(successes)),
        "return_mean": float(np.mean(returns)),
        "first_seed": seed,
    }


class _Checkpoint(BaseCallback):
    """Save model, replay buffer (and ``VecNormalize`` statistics) every ``every`` steps so an
    interrupted run resumes."""

    def __init__(self, every: int, workdir: Path):
        super().__init__()
        self.every = every
        self.workdir = workdir

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.model.save(self.workdir / "last.zip")
            self.model.save_replay_buffer(self.workdir / "last_buffer.pkl")
            normalizer = self.model.get_vec_normalize_env()
            if normalizer is not None:
                normalizer.save(str(self.workdir / "last_vecnormalize.pkl"))
        return True


class _SaveNormalizerOnNewBest(BaseCallback):
    """``EvalCallback``'s ``callback_on_new_best``: keep the ``VecNormalize`` statistics of the
    best model beside ``best_model.zip``."""

    def __init__(self, path: Path):
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        normalizer = self.model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(self.path))
        return True


class _EvalCallbackBySuccess(EvalCallback):
    """SB3's ``EvalCallback``, keeping as ``best_model.zip`` the model of the highest success rate
    (``is_success``), ties broken by the mean return, instead of the highest mean return.

    MA Highway judges its expert by how often it overtakes; its return also counts progress and
    lane rewards, and the model of the best return can overtake less often than another
    (issue 13). Each new best is recorded in ``best_model.json`` (timestep, success rate, mean
    return), which a resumed run reads back so that it never replaces a better model; a run that
    chose by return until then has no such record, and its next evaluation starts the choice afresh.

    :param args: passed to ``EvalCallback``.
    :param kwargs: passed to ``EvalCallback``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.best_score = (-np.inf, -np.inf)
        record = None if self.best_model_save_path is None else Path(self.best_model_save_path) / "best_model.json"
        if record is not None and record.exists():
            best = json.loads(record.read_text())
            if best.get("select_by") == "success":
                self.best_score = (best["success_rate"], best["return_mean"])

    def _on_step(self) -> bool:
        if not (self.eval_freq > 0 and self.n_calls % self.eval_freq == 0):
            return super()._on_step()
        # SB3's own choice by return is switched off for this evaluation (it never beats inf).
        best_mean_reward, self.best_mean_reward = self.best_mean_reward, np.inf
        continue_training = super()._on_step()
        self.best_mean_reward = best_mean_reward
        if not self._is_success_buffer:
            raise RuntimeError("--select-by success: the evaluation episodes reported no is_success")
        score = (float(np.mean(self._is_success_buffer)), float(self.last_mean_reward))
        if score > self.best_score:
            self.best_score, self.best_mean_reward = score, score[1]
            if self.best_model_save_path is not None:
                self.model.save(os.path.join(self.best_model_save_path, "best_model"))
                best = {"select_by": "success", "timestep": self.num_timesteps, "success_rate": score[0], "return_mean": score[1]}
                (Path(self.best_model_save_path) / "best_model.json").write_text(json.dumps(best, indent=2) + "\n")
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step() and continue_training
        return continue_training


if __name__ == "__main__":
    # ``python -m sb3_teampref.humans.train_oracle``: the command line lives in the CLI layer,
    # run by name so that this library module never imports it (setup.cfg's import contract).
    runpy.run_module("sb3_teampref.cli.train_oracle", run_name="__main__", alter_sys=True)
