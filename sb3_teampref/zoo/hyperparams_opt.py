"""Optuna search space for TeamPbrlSAC, on top of rl_zoo3's SAC sampler.

rl_zoo3 calls ``HYPERPARAMS_SAMPLER[algo](trial, n_actions, n_envs, additional_args)`` for each
trial and ``HYPERPARAMS_CONVERTER[algo](params)`` when it reloads a trial from a study
(``--trial-id``). The PbRL knobs are sampled under their constructor names, so SAC's converter
passes them through unchanged.

The domain family and the method's switches reach the sampler as trial user attributes
(``family``, ``exploration_bonus``, ``semi_supervised``), set by
:class:`~sb3_teampref.zoo.exp_manager.TeamExperimentManager` before each trial; they are
stored in the study with the trial. RUNE's ``beta_0`` is searched only when the exploration
bonus is on, SURF's ``tau`` only with semi-supervised learning.
"""

from __future__ import annotations

from typing import Any

import optuna
from rl_zoo3.hyperparams_opt import convert_offpolicy_params, sample_sac_params

from sb3_teampref.feedback.query_samplers import QUERY_SAMPLERS

__all__ = ["SEARCH_SPACE", "convert_team_pbrl_sac_params", "sample_team_pbrl_sac_params"]

#: Categorical choices per domain family; the paper's Table 6 value is always among them.
#: Highway segments stay well inside its 150-step episodes, SURF's 2 w included.
SEARCH_SPACE: dict[str, dict[str, list[int]]] = {
    "mujoco": {
        "segment_length": [25, 50, 100],
        "feedback_freq": [2000, 5000, 10000, 20000],
        "queries_per_session": [10, 14, 25, 50],
        "reward_epochs": [10, 25, 50, 100],
    },
    "highway": {
        "segment_length": [10, 15, 20, 30],
        "feedback_freq": [250, 500, 1000],
        "queries_per_session": [10, 25, 50],
        "reward_epochs": [10, 25, 50, 100],
    },
}


def sample_team_pbrl_sac_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """rl_zoo3's SAC search space plus the PbRL knobs.

    :param trial: the Optuna trial; its user attributes carry the family and method switches.
    :param n_actions: the AI agent's action dimension (rl_zoo3's argument, unused by SAC's sampler).
    :param n_envs: number of training envs.
    :param additional_args: rl_zoo3's extra sampler arguments (HER settings).
    :return: constructor keyword arguments.
    """
    hyperparams = sample_sac_params(trial, n_actions, n_envs, additional_args)
    space = SEARCH_SPACE[trial.user_attrs.get("family", "mujoco")]
    for name, choices in space.items():
        hyperparams[name] = trial.suggest_categorical(name, choices)
    hyperparams["reward_learning_rate"] = trial.suggest_float("reward_learning_rate", 1e-4, 3e-3, log=True)
    hyperparams["query_sampler"] = trial.suggest_categorical("query_sampler", sorted(QUERY_SAMPLERS))
    if trial.user_attrs.get("exploration_bonus", False):
        hyperparams["rune_beta0"] = trial.suggest_float("rune_beta0", 1e-3, 0.5, log=True)
    if trial.user_attrs.get("semi_supervised", False):
        hyperparams["surf_tau"] = trial.suggest_float("surf_tau", 0.8, 0.99)
    return hyperparams


def convert_team_pbrl_sac_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """A stored trial's parameters back to constructor arguments (``--trial-id``).

    :param sampled_params: ``trial.params`` of a finished trial.
    """
    return convert_offpolicy_params(sampled_params)
