"""rl_zoo3's ExperimentManager, taught the few things a team PbRL run needs.

For the TeamPbrlSAC keys (:data:`ALGO_METHODS`), and only for them:

* the hyperparameter file defaults to the shipped CPU profile and ``-conf cpu`` / ``-conf
  paper`` name the shipped profiles; the whole file and the merged entry (``-params``
  included) are validated before any env is built (:func:`~sb3_teampref.zoo.config.validate_zoo_config`);
* a method key (``team_surf``, ...) applies its method and, on Highway, its segment length
  (Tables 7 and 8) between the file and ``-params``;
* ``--trial-id 0`` loads trial 0 (rl_zoo3 tests the id for truth and skips it);
* the evaluation env keeps the training env's human policies with full access
  (``access_budget=1``) unless ``--eval-env-kwargs`` says otherwise: evaluation, and so the
  Optuna objective, is the true team return with the real human, whatever the access budget
  of training. The learned reward never enters it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import optuna
from rl_zoo3.exp_manager import ExperimentManager
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.team_pbrl_sac import METHOD_SEGMENT_LENGTH, METHODS
from sb3_teampref.envs.registry import DOMAINS
from sb3_teampref.zoo.config import PROFILES, ZooConfigError, check_entry, validate_zoo_config, zoo_config_path

__all__ = ["ALGO_METHODS", "TeamExperimentManager"]

#: rl_zoo3 algorithm keys backed by TeamPbrlSAC, and the method each one presets.
ALGO_METHODS: dict[str, str | None] = {"team_pbrl_sac": None, "team_pebble": "pebble", "team_surf": "surf", "team_rune": "rune"}


class TeamExperimentManager(ExperimentManager):
    """rl_zoo3's :class:`ExperimentManager`; see the module docstring for what changes."""

    def __init__(self, args: Any, algo: str, env_id: str, *pargs: Any, **kwargs: Any) -> None:
        super().__init__(args, algo, env_id, *pargs, **kwargs)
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
        if env_id not in DOMAINS:
            raise ZooConfigError(f"--env {env_id} is not a team env; TeamPbrlSAC runs on {sorted(DOMAINS)}")
        overrides: dict[str, Any] = {}
        method = ALGO_METHODS[self.algo]
        if method is not None:
            overrides["method"] = method
            segment = METHOD_SEGMENT_LENGTH.get((method, DOMAINS[env_id].family))
            if segment is not None:
                overrides["segment_length"] = segment
        trial_id, self.trial_id = self.trial_id, None
        if self.storage and self.study_name and trial_id is not None:
            print(f"Loading trial {trial_id} from Optuna study {self.study_name}...")
            overrides.update(self.load_trial(self.storage, self.study_name, trial_id))
        # File < method preset < study trial < -params, as rl_zoo3 orders file < trial < -params.
        custom, self.custom_hyperparams = self.custom_hyperparams, {**overrides, **(self.custom_hyperparams or {})}
        try:
            hyperparams, saved = super().read_hyperparameters()
        finally:
            self.custom_hyperparams, self.trial_id = custom, trial_id
        check_entry(env_id, hyperparams, f"{self.config} with -params")
        return hyperparams, saved

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> VecEnv:
        if self.is_team and eval_env and self._eval_env_kwargs_args is None:
            self.eval_env_kwargs = {**self.env_kwargs, "access_budget": 1.0}
        return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)

    def objective(self, trial: optuna.Trial) -> float:
        if self.is_team:
            # What the PbRL sampler needs to know, stored with the trial.
            method = self._hyperparams.get("method", "pebble")
            trial.set_user_attr("family", DOMAINS[self.env_name.gym_id].family)
            for switch, default in METHODS[method].items():
                value = self._hyperparams.get(switch)
                trial.set_user_attr(switch, bool(default if value is None else value))
        return super().objective(trial)
