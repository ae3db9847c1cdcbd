"""rl_zoo3's ExperimentManager, taught the few things a team PbRL run needs.

For the TeamPbrlSAC keys (:data:`ALGO_METHODS`), and only for them:

* the hyperparameter file defaults to the shipped CPU profile and ``-conf cpu`` / ``-conf
  paper`` name the shipped profiles; the whole file and the merged entry (``-params``
  included) are validated before any env is built (:func:`~sb3_teampref.zoo.config.validate_zoo_config`);
* the model is built the way every run is (:mod:`sb3_teampref.zoo.run_builder`): the file's
  entry < the method key's preset (``team_surf``, ...: its method and, on Highway, its segment
  length, Tables 7 and 8) < a study trial < ``-params``
  (:func:`~sb3_teampref.zoo.run_builder.method_layer`), then
  :func:`~sb3_teampref.zoo.run_builder.make_model`; a ``-params`` method other than the key's
  is refused;
* ``-optimize`` builds each trial's model the same way, with the trial's hyperparameters over
  the entry and the run's ``--seed`` (rl_zoo3 leaves a trial's model unseeded), the evaluation
  env made before the model as ``train`` makes it: a trial's model, its training and its
  evaluations are those of ``train --trial-id N`` with the same flags (``-n``, ``--seed``,
  ``-params``, ``--eval-freq`` at ``-n / --n-evaluations``);
* ``--trial-id 0`` loads trial 0 (rl_zoo3 tests the id for truth and skips it);
* the evaluation env keeps the training env's human policies with full access
  (``access_budget=1``) unless ``--eval-env-kwargs`` says otherwise: evaluation, and so the
  Optuna objective, is the true team return with the real human, whatever the access budget
  of training. The learned reward never enters it; the printed ``eval_env_kwargs`` are the ones
  used;
* ``--env-kwargs`` and ``--eval-env-kwargs`` are checked like the file's ``env_kwargs``;
* ``--save-freq`` saves whole, crash-safe checkpoints and ``-i CHECKPOINT`` resumes one, its
  schedule going on (:mod:`sb3_teampref.zoo.checkpoints`);
* a run that fails before its model is saved leaves no run folder behind, so that ``enjoy``
  and the next run's id do not pick up an empty one;
* a database ``--storage`` URL is opened before any env is built (one line when it cannot be);
  ``-optimize`` on it runs with Optuna's heartbeat, fails and retries the trials of dead
  workers, and holds ``--max-total-trials`` trials at the end
  (:mod:`sb3_teampref.zoo.distributed`);
* each trial records the worker that ran it (user attribute ``worker``: ``host:pid``);
* any Gymnasium id that is no team env (``--env Hopper-v5``) trains a single-agent team: each
  env is wrapped in a :class:`~sb3_teampref.envs.team_env.TeamEnv` with no human, takes the
  file's entry for it or its ``default`` entry (the shipped profiles': the MA MuJoCo
  schedule), and refuses human settings.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import optuna
from rl_zoo3.callbacks import TrialEvalCallback
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER
from rl_zoo3.utils import StoreDict, get_callback_list
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.team_pbrl_sac import METHODS
from sb3_teampref.envs.registry import DOMAINS, env_family, is_single_agent_id
from sb3_teampref.envs.team_env import TeamEnv
from sb3_teampref.zoo.checkpoints import CheckpointedRuns
from sb3_teampref.zoo.config import (
    PROFILES,
    ZooConfigError,
    check_entry,
    check_env_kwargs,
    validate_zoo_config,
    zoo_config_path,
)
from sb3_teampref.zoo.distributed import (
    POLL_SECONDS,
    CappedStudy,
    Heartbeat,
    optimize_until,
    redact_url,
    storage_for_run,
)
from sb3_teampref.zoo.run_builder import make_model, method_layer

__all__ = ["ALGO_METHODS", "TeamExperimentManager", "accept_bare_words"]

#: rl_zoo3 algorithm keys backed by TeamPbrlSAC, and the method each one presets.
ALGO_METHODS: dict[str, str | None] = {"team_pbrl_sac": None, "team_pebble": "pebble", "team_surf": "surf", "team_rune": "rune"}


class TeamExperimentManager(CheckpointedRuns, ExperimentManager):
    """rl_zoo3's :class:`ExperimentManager`; see the module docstring for what changes.

    :param heartbeat: the heartbeat flags given (``sb3-teampref train --heartbeat-interval``
        ...); ``None``: none given, so a database storage gets :class:`Heartbeat`'s defaults.
        The other arguments are rl_zoo3's.
    """

    def __init__(self, args: Any, algo: str, env_id: str, *pargs: Any, heartbeat: Heartbeat | None = None, **kwargs: Any) -> None:
        super().__init__(args, algo, env_id, *pargs, **kwargs)
        self.heartbeat = heartbeat
        self._optuna_storage: optuna.storages.RDBStorage | None = None
        self.is_team = algo in ALGO_METHODS
        if self.is_team:
            config = kwargs.get("config")
            if config is None or config in PROFILES:
                self.config = str(zoo_config_path(config or "cpu"))

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        if not self.is_team:
            return super().read_hyperparameters()
        if Path(self.config).suffix in (".yml", ".yaml"):
            validate_zoo_config(self.config)
        env_id = self.env_name.gym_id
        if env_id not in DOMAINS and not is_single_agent_id(env_id):
            raise ZooConfigError(
                f"--env {env_id} is no registered Gymnasium id; TeamPbrlSAC runs on the team envs {sorted(DOMAINS)} "
                "and, as a single-agent team, on any Gymnasium id with a Box action space"
            )
        overrides: dict[str, Any] = {}
        trial_id, self.trial_id = self.trial_id, None
        if self.storage and self.study_name and trial_id is not None:
            print(f"Loading trial {trial_id} from Optuna study {self.study_name}...")
            overrides.update(self.load_trial(self.storage, self.study_name, trial_id))
        overrides.update(self.custom_hyperparams or {})  # rl_zoo3's order: trial < -params
        method = ALGO_METHODS[self.algo]
        if method is not None and overrides.get("method", method) != method:
            raise ZooConfigError(
                f"-params method:{overrides['method']!r}: --algo {self.algo} trains method {method!r}; "
                "leave method out, or pick it with --algo team_pbrl_sac -params method:..."
            )
        # File < method preset < study trial < -params: the run builder's layer over the file.
        custom, self.custom_hyperparams = self.custom_hyperparams, method_layer(env_id, method, overrides)
        try:
            hyperparams, saved = super().read_hyperparameters()
        finally:
            self.custom_hyperparams, self.trial_id = custom, trial_id
        # The flags first: --env-kwargs replaces the file's env_kwargs in the merged entry.
        check_env_kwargs(env_id, self.env_kwargs, "--env-kwargs")
        check_env_kwargs(env_id, self._eval_env_kwargs_args or {}, "--eval-env-kwargs")
        check_entry(env_id, hyperparams, f"{self.config} with -params")
        return hyperparams, saved

    def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> tuple[dict[str, Any], Any, Any, Any]:
        # rl_zoo3 takes the file's env_kwargs here; the eval env kwargs follow, so that
        # setup_experiment prints the ones used.
        processed = super()._preprocess_hyperparams(hyperparams)
        self._set_team_eval_env_kwargs()
        if self.is_team and self._single_agent:  # every env (training and evaluation) a TeamEnv with no human
            hyperparams, env_wrapper, callbacks, vec_env_wrapper = processed
            processed = hyperparams, _single_agent_wrapper(env_wrapper), callbacks, vec_env_wrapper
        return processed

    @property
    def _single_agent(self) -> bool:
        return is_single_agent_id(self.env_name.gym_id)

    def _set_team_eval_env_kwargs(self) -> None:
        """The training env kwargs with full access, unless ``--eval-env-kwargs`` was given
        (a single-agent team: the training env kwargs, its base env's)."""
        if self.is_team and self._eval_env_kwargs_args is None:
            full_access = {} if self._single_agent else {"access_budget": 1.0}
            self.eval_env_kwargs = {**self.env_kwargs, **full_access}

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> VecEnv:
        if eval_env:
            self._set_team_eval_env_kwargs()
        return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)

    def create_log_folder(self) -> None:
        self._made_run_folder = not Path(self.save_path).exists()
        super().create_log_folder()

    def setup_experiment(self) -> tuple[BaseAlgorithm, dict[str, Any]] | None:
        self._open_storage()
        try:
            return self._setup_team_experiment() if self.is_team else super().setup_experiment()
        except BaseException:
            self._remove_empty_run_folder()
            raise

    def _setup_team_experiment(self) -> tuple[BaseAlgorithm, dict[str, Any]] | None:
        """rl_zoo3's ``setup_experiment`` (2.9), step for step, with a new model from the run
        builder (:func:`~sb3_teampref.zoo.run_builder.make_model`) instead of ``ALGOS[algo](...)``."""
        unprocessed_hyperparams, saved_hyperparams = self.read_hyperparameters()
        hyperparams, self.env_wrapper, self.callbacks, self.vec_env_wrapper = self._preprocess_hyperparams(
            unprocessed_hyperparams
        )
        if self.env_kwargs:
            print(f"env_kwargs={self.env_kwargs}")
        if self.eval_env_kwargs:
            print(f"eval_env_kwargs={self.eval_env_kwargs}")
        self.create_log_folder()
        self.create_callbacks()
        env = self.create_envs(1 if self.optimize_hyperparameters else self.n_envs, no_log=False)
        self._hyperparams = self._preprocess_action_noise(hyperparams, saved_hyperparams, env)
        if self.continue_training:
            model = self._load_pretrained_agent(self._hyperparams, env)
        elif self.optimize_hyperparameters:
            env.close()
            return None
        else:
            model = self._team_model(env, self._hyperparams, tensorboard_log=self.tensorboard_log, verbose=self.verbose)
        self._save_config(saved_hyperparams)
        return model, saved_hyperparams

    def _team_model(self, env: VecEnv, hyperparams: dict[str, Any], tensorboard_log: str | None, verbose: int) -> BaseAlgorithm:
        """A new model from the run builder (:func:`~sb3_teampref.zoo.run_builder.make_model`),
        seeded with the run's ``--seed``: a run's and a trial's.

        :param env: the training env (rl_zoo3's VecEnv).
        :param hyperparams: the resolved entry (``policy`` and the method included).
        :param tensorboard_log: the model's TensorBoard folder (``None`` for a trial).
        :param verbose: the model's verbosity.
        """
        kwargs = dict(hyperparams)
        policy, method = kwargs.pop("policy", "MlpPolicy"), kwargs.get("method", "pebble")
        return make_model(
            method, env, policy, self.seed, tensorboard_log=tensorboard_log, verbose=verbose, device=self.device, **kwargs
        )

    def learn(self, model: BaseAlgorithm) -> None:
        try:
            super().learn(model)
        except BaseException:
            self._remove_empty_run_folder()
            raise

    def _remove_empty_run_folder(self) -> None:
        """Remove the run folder this manager made when it holds no model (``.zip``) yet."""
        run = Path(self.save_path)
        if self.is_team and getattr(self, "_made_run_folder", False) and run.is_dir() and not any(run.rglob("*.zip")):
            shutil.rmtree(run, ignore_errors=True)
            print(f"Removed {run}: the run failed before saving a model")

    def _open_storage(self) -> None:
        """Open a database ``--storage`` now, so that a bad URL stops the run before any work."""
        self._optuna_storage = storage_for_run(
            self.storage, self.optimize_hyperparameters, self.trial_id is not None, self.heartbeat
        )
        if self._optuna_storage is not None and self.optimize_hyperparameters:
            print(f"Optuna storage {redact_url(self.storage)}: {(self.heartbeat or Heartbeat()).describe()}")

    def hyperparameters_optimization(self) -> None:
        heartbeat = self.heartbeat or Heartbeat()
        if self._optuna_storage is None or not heartbeat.enabled:
            super().hyperparameters_optimization()
            return
        study = optuna.create_study(
            sampler=self._create_sampler(self.sampler),
            pruner=self._create_pruner(self.pruner),
            storage=self._optuna_storage,
            study_name=self.study_name,
            load_if_exists=True,
            direction="maximize",
        )
        try:
            if self.max_total_trials is None:
                study.optimize(self.objective, n_jobs=self.n_jobs, n_trials=self.n_trials, gc_after_trial=True)
            else:
                capped = CappedStudy(study.study_name, self._optuna_storage, self.max_total_trials, study.sampler, study.pruner)
                optimize_until(capped, self.objective, poll_seconds=min(POLL_SECONDS, heartbeat.interval), n_jobs=self.n_jobs)
        except KeyboardInterrupt:
            pass
        # rl_zoo3 reports the study (best trial, report_*.csv and .pkl, plots); with a cap it
        # has already reached, it runs no trial of its own.
        cap, self.max_total_trials = self.max_total_trials, 0
        try:
            super().hyperparameters_optimization()
        finally:
            self.max_total_trials = cap

    def objective(self, trial: optuna.Trial) -> float:
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        if self.is_team:
            # What the PbRL sampler needs to know, stored with the trial.
            method = self._hyperparams.get("method", "pebble")
            trial.set_user_attr("family", env_family(self.env_name.gym_id))
            for switch, default in METHODS[method].items():
                value = self._hyperparams.get(switch)
                trial.set_user_attr(switch, bool(default if value is None else value))
            return self._team_objective(trial)
        return super().objective(trial)

    def _team_objective(self, trial: optuna.Trial) -> float:
        """rl_zoo3's ``objective`` (2.9), step for step, with the trial's model from the run
        builder (:meth:`_team_model`, seeded with ``--seed``) instead of ``ALGOS[algo](..., seed=None)``,
        and the evaluation env made before the model, as ``train`` makes them."""
        kwargs = self._hyperparams.copy()
        additional_args = {
            "using_her_replay_buffer": kwargs.get("replay_buffer_class") == HerReplayBuffer,
            "her_kwargs": kwargs.get("replay_buffer_kwargs", {}),
        }
        sampled_hyperparams = HYPERPARAMS_SAMPLER[self.algo](trial, self.n_actions, self.n_envs, additional_args)
        kwargs.update(sampled_hyperparams)
        eval_env = self.create_envs(n_envs=self.n_eval_envs, eval_env=True)
        env = self.create_envs(self.n_envs, no_log=True)
        trial_verbosity = self.verbose if self.verbose >= 2 else 0  # rl_zoo3: a quiet trial, unless debugging
        try:
            model = self._team_model(env, kwargs, tensorboard_log=None, verbose=trial_verbosity)
        except BaseException:
            env.close()
            eval_env.close()
            raise
        optuna_eval_freq = max(int(self.n_timesteps / self.n_evaluations) // self.n_envs, 1)
        path = None
        if self.optimization_log_path is not None:
            path = os.path.join(self.optimization_log_path, f"trial_{trial.number!s}")
        callbacks = get_callback_list({"callback": self.specified_callbacks})
        eval_callback = TrialEvalCallback(
            eval_env,
            trial,
            best_model_save_path=path,
            log_path=path,
            n_eval_episodes=self.n_eval_episodes,
            eval_freq=optuna_eval_freq,
            deterministic=self.deterministic_eval,
        )
        callbacks.append(eval_callback)
        try:
            model.learn(self.n_timesteps, callback=callbacks)
        except (AssertionError, ValueError) as error:  # rl_zoo3: hyperparameters that give NaNs are pruned
            print(error)
            print("============")
            print(f"Sampled hyperparams: {sampled_hyperparams}")
            raise optuna.exceptions.TrialPruned() from error
        finally:
            model.env.close()
            eval_env.close()
        if eval_callback.is_pruned:
            raise optuna.exceptions.TrialPruned()
        return eval_callback.last_mean_reward


def _single_agent_wrapper(env_wrapper: Callable[[Any], Any] | None) -> Callable[[Any], Any]:
    """rl_zoo3's ``env_wrapper`` (``None`` or the file's) with a single-agent TeamEnv outside it."""
    if env_wrapper is None:
        return TeamEnv

    def wrap(env: Any) -> TeamEnv:
        return TeamEnv(env_wrapper(env))

    return wrap


def _store_dict(
    self: StoreDict,
    parser: argparse.ArgumentParser,
    namespace: argparse.Namespace,
    values: Sequence[str],
    option_string: str | None = None,
) -> None:
    """rl_zoo3's ``StoreDict`` (``key:value`` evaluated as Python), taking a bare word as a string."""
    parsed: dict[str, Any] = {}
    for argument in values:
        key, colon, value = argument.partition(":")
        if not colon:
            parser.error(f"{option_string} {argument}: expected key:value, e.g. access_budget:0.5")
        try:
            parsed[key] = eval(value)  # as rl_zoo3: numbers, lists, dict(...), quoted strings
        except NameError:
            parsed[key] = value  # a bare word (flexible, halfcheetah_seed1, logs/human.npz) is the string
        except SyntaxError:
            parser.error(f"{option_string} {argument}: {value!r} is not a Python value; quote a string as {key}:\"'{value}'\"")
    setattr(namespace, self.dest, parsed)


def accept_bare_words() -> None:
    """Let rl_zoo3's ``key:value`` flags (``--env-kwargs``, ``-params``, ...) take a bare word.

    ``--env-kwargs human_policies:flexible`` then means ``human_policies:"'flexible'"``; any
    value Python can evaluate keeps rl_zoo3's meaning. Patches ``rl_zoo3.utils.StoreDict`` in
    place, so every rl_zoo3 script's parser uses it; idempotent.
    """
    StoreDict.__call__ = _store_dict
