"""Crash-safe checkpoints and resumes for ``sb3-teampref train`` (``--save-freq``, ``-i``).

:class:`CheckpointedRuns` is a part of :class:`~sb3_teampref.zoo.exp_manager.TeamExperimentManager`;
for the TeamPbrlSAC keys, and only for them:

* ``--save-freq N`` saves whole checkpoints with
  :class:`~sb3_teampref.algorithms.checkpoint.TeamCheckpointCallback` (model, reward model,
  labels, schedule, random streams, replay buffer; every file atomic, the zip last) instead of
  SB3's ``CheckpointCallback``;
* the labels go to ``<run folder>/preferences.npz`` after every session (unless
  ``preferences_path`` is set), so that a kill between two checkpoints loses none;
* ``-i <run folder>/rl_model_<N>_steps.zip`` resumes that checkpoint with
  :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`: its buffer, its random streams,
  the labels given after it (from its run's label file), and its own hyperparameters (the
  config file and ``-params`` do not change a resumed schedule). ``-n`` (or the file's
  ``n_timesteps``) is the run's total: training goes on from step ``N`` to it, the step count
  and the schedule continuing. The new run folder gets a checkpoint at once.
"""

from __future__ import annotations

import os
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, checkpoint_files, load_checkpoint
from sb3_teampref.zoo.config import ZooConfigError

__all__ = ["LABELS_FILE", "CheckpointedRuns"]

#: The label file of a zoo run, in its run folder.
LABELS_FILE = "preferences.npz"


class CheckpointedRuns:
    """rl_zoo3 ``ExperimentManager`` methods for whole checkpoints and resumes (module docstring).

    Mixed in before rl_zoo3's ``ExperimentManager``; acts only where ``self.is_team``.
    """

    is_team: bool
    save_path: str
    trained_agent: str
    continue_training: bool
    optimize_hyperparameters: bool
    callbacks: list
    n_timesteps: int

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        if self.is_team and self.continue_training:  # before any env or folder is made
            files = checkpoint_files(self.trained_agent)
            if not files["replay_buffer"].is_file():
                raise ZooConfigError(
                    f"-i {self.trained_agent}: its replay buffer file {files['replay_buffer']} does not exist; "
                    "a TeamPbrlSAC run resumes from a whole checkpoint (--save-freq)"
                )
        return super().read_hyperparameters()  # type: ignore[misc]

    def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> tuple[dict[str, Any], Any, Any, Any]:
        processed = super()._preprocess_hyperparams(hyperparams)  # type: ignore[misc]
        if self.is_team and not self.optimize_hyperparameters and processed[0].get("preferences_path") is None:
            processed[0]["preferences_path"] = os.path.join(self.save_path, LABELS_FILE)
        return processed

    def create_callbacks(self) -> None:
        super().create_callbacks()  # type: ignore[misc]
        if self.is_team:
            self.callbacks = [
                TeamCheckpointCallback(cb.save_freq, cb.save_path, cb.name_prefix, verbose=cb.verbose)
                if type(cb) is CheckpointCallback
                else cb
                for cb in self.callbacks
            ]

    def _load_pretrained_agent(self, hyperparams: dict[str, Any], env: VecEnv) -> BaseAlgorithm:
        if not self.is_team:
            return super()._load_pretrained_agent(hyperparams, env)  # type: ignore[misc]
        print(f"Resuming {self.trained_agent} with its own hyperparameters and schedule")
        model = load_checkpoint(
            self.trained_agent,
            env=env,
            preferences_path=os.path.join(self.save_path, LABELS_FILE),
            tensorboard_log=self.tensorboard_log,  # type: ignore[attr-defined]
            verbose=self.verbose,  # type: ignore[attr-defined]
            device=self.device,  # type: ignore[attr-defined]
        )
        print(
            f"Resumed at step {model.num_timesteps} of {self.n_timesteps}: {model.feedback_sessions} sessions, "
            f"{model.preferences.n_labelled} labels, {model.labels_left} left"
        )
        return model

    def learn(self, model: BaseAlgorithm) -> None:
        if not (self.is_team and self.continue_training):
            super().learn(model)  # type: ignore[misc]
            return
        total, self.n_timesteps = self.n_timesteps, max(int(self.n_timesteps) - model.num_timesteps, 0)
        try:
            super().learn(_Continuing(model))  # type: ignore[misc]
        finally:
            self.n_timesteps = total


class _Continuing:
    """A model whose ``learn()`` goes on counting steps (rl_zoo3's ``learn`` resets them)."""

    def __init__(self, model: BaseAlgorithm) -> None:
        self._model = model

    def learn(self, total_timesteps: int, **kwargs: Any) -> BaseAlgorithm:
        return self._model.learn(total_timesteps, reset_num_timesteps=False, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)
