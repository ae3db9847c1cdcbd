"""``TeamPbrlSAC``: SAC for the AI agent of a human-AI team, trained from preferences only.

PEBBLE (Lee et al. 2021) for human-AI teams, the paper's Algorithm 1: the AI agent never sees the
env reward; a reward model learned from a teacher's preferences between pairs of joint-behaviour
segments replaces it. The constructor stores what :func:`~sb3_teampref.algorithms.builders.build_parts`
makes of its arguments (the team env, the :class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig`,
the sampler, the teacher). The feedback schedule lives in
:class:`~sb3_teampref.algorithms.reward_model_callback.RewardModelCallback`, the transitions and
their relabeling in :class:`~sb3_teampref.data.buffers.TeamReplayBuffer`, the crash recovery in
:mod:`~sb3_teampref.algorithms.label_recovery`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms import builders, label_recovery, reward_model_callback
from sb3_teampref.algorithms.builders import eval_env_kwargs, team_env_kwargs
from sb3_teampref.algorithms.fast_sac import FastSAC, check_manual_backward
from sb3_teampref.algorithms.pbrl_config import ARGUMENTS, CONFIG_FIELDS, METHOD_SEGMENT_LENGTH, METHODS, PBRL_DEFAULTS
from sb3_teampref.algorithms.reward_model_callback import SCHEDULE_VIEWS, FeedbackSchedule, RewardModelCallback
from sb3_teampref.data.buffers import TeamReplayBuffer
from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs
from sb3_teampref.feedback.query_samplers import QuerySampler
from sb3_teampref.feedback.teachers import Teacher
from sb3_teampref.humans.human_model import HumanModel
from sb3_teampref.humans.policies import HumanPolicySpec
from sb3_teampref.rewards.reward_model import RewardEnsemble
from sb3_teampref.rewards.reward_source import normalising_scale

__all__ = ["METHODS", "METHOD_SEGMENT_LENGTH", "PBRL_DEFAULTS", "TeamPbrlSAC", "eval_env_kwargs", "team_env_kwargs"]


class TeamPbrlSAC(FastSAC):
    """SAC on a preference-learned reward for the AI agent of a human-AI team (PEBBLE).

    :param env: a team env id (``"MAHalfCheetah"`` or ``"MAHalfCheetah-v0"``), a
        :class:`~sb3_teampref.TeamEnv` (possibly wrapped) or a VecEnv of them. Any other
        Gymnasium id with a ``Box`` action space (``"HalfCheetah-v5"``) or non-team env instance
        is a single-agent team (``TeamEnv(env)``): no human, the AI agent controls the whole
        action, and the human arguments below are refused. A VecEnv of single agents:
        ``make_vec_env(env_id, wrapper_class=TeamEnv)``.
    :param policy: SAC policy (``"MlpPolicy"``); SAC's networks keep SB3's defaults.
    :param method: ``"pebble"``, ``"surf"`` or ``"rune"`` (:data:`METHODS`): the presets of the
        preference-learning settings, the keyword arguments from ``method`` to
        ``surf_unlabeled_per_query`` and from ``segment_length`` to ``reward_epochs``, with
        ``query_window``, ``state_entropy_k``, ``reset_critic_updates``, ``skip_absorbing_pairs``,
        ``learned_reward_offset`` (by default 1.0 where episodes end when the body falls,
        so that falling never pays; else 0.0), ``normalize_learned_reward`` (off),
        ``state_only_reward`` (off: ``r_hat(s, a_joint)``), ``recent_batch_share`` (0.0: SAC's
        batches uniform over the buffer; QPA's hybrid experience replay: 0.5) and
        ``recent_batch_window`` (``None``: the query window). They resolve once into ``model.config``, a
        :class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig` that documents each (the
        ``surf_*`` arguments set its ``surf`` field), and read as ``model.<name>``.
    :param human_policies: only when ``env`` is a team env id, as the next three: the human
        policy or policies (Human Flexibility: one drawn per episode). Default: the domain's
        first shipped oracle (Specified Orchestration); ``"flexible"``: its three oracles.
    :param access_budget: the access budget ``H_B`` in ``[0, 1]``, the share of the
        ``learn()`` timesteps during which the human policy acts.
    :param human_after_budget: who acts for the human once the budget is spent (else the env's
        setting): ``"random"`` (uniform random actions, the paper) or ``"bc"``:
        :attr:`human_model`, an MLP behaviour-cloned on the buffer's oracle-sourced
        (observation, human action) pairs, refitted at every session while access lasts and
        once more right before the first step without access.
    :param human_model_kwargs: with ``"bc"``: :class:`~sb3_teampref.humans.human_model.HumanModel`
        arguments (``net_arch``, ``learning_rate``, ``batch_size``, ``gradient_steps``,
        ``holdout_share``).
    :param query_sampler: ``"uniform"``, ``"disagreement"``, ``"entropy"``, ``"kcenter"``,
        ``"kcenter_disagreement"``, ``"kcenter_entropy"`` or a
        :class:`~sb3_teampref.feedback.query_samplers.QuerySampler`; the first session is uniform.
    :param teacher: a B-Pref teacher preset (``"oracle"``, ``"noisy"``, ``"mistake"``,
        ``"skip"``, ``"equal"``, ``"myopic"``), ``"web"`` (a person labels in the browser:
        :class:`~sb3_teampref.feedback.web.WebTeacher`), a
        :class:`~sb3_teampref.feedback.teachers.Teacher`, or a callable ``queries -> labels``.
    :param teacher_kwargs: the preset's (``{"eps_mistake": 0.2}``) or the WebTeacher's
        (``{"timeout": 600, "labels_dir": "labels"}``) parameters. A scripted preset takes the
        domain family's defaults first (:data:`~sb3_teampref.algorithms.pbrl_config.TEACHER_DEFAULTS`:
        on MA Highway exact ties are labelled 0.5; ``{"ties": "random"}`` is the paper's coin flip).
    :param preferences_path: if set, the labels are written to this ``.npz`` after every
        session, so no crash loses labels.
    :param learning_starts: random seed steps (B-Pref: 1 000).
    :param fast_update: SAC's gradient steps run as :class:`~sb3_teampref.FastSAC`'s (SB3's
        ``SAC.train()`` update, faster, with fused Adam); ``False``: SB3's own.
    :param manual_backward: FastSAC's hand-written backward (``True``, or ``"compile"``:
        through ``torch.compile``; see :class:`~sb3_teampref.FastSAC`); ``False`` (the default):
        autograd. Only with ``fast_update``.
    :param kwargs: every other SB3 ``SAC`` argument.
    """

    # Reuse SAC's policy aliases ("MlpPolicy", ...).
    policy_aliases: ClassVar = SAC.policy_aliases
    replay_buffer: TeamReplayBuffer

    def __init__(
        self,
        env: str | gym.Env | VecEnv | None,
        policy: str | type = "MlpPolicy",
        *,
        method: str = "pebble",
        exploration_bonus: bool | None = None,
        rune_beta0: float = 0.05,
        rune_decay: float = 1e-5,
        semi_supervised: bool | None = None,
        surf_mu: int = 4,
        surf_tau: float = 0.95,
        surf_lambda: float = 1.0,
        surf_crop: int = 5,
        surf_unlabeled_per_query: int = 10,
        human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
        access_budget: float | None = None,
        human_after_budget: str | None = None,
        human_model_kwargs: dict[str, Any] | None = None,
        segment_length: int | None = None,
        feedback_freq: int | None = None,
        queries_per_session: int | None = None,
        max_labels: int | None = None,
        unsupervised_steps: int | None = None,
        ensemble_size: int = 3,
        reward_learning_rate: float = 3e-4,
        reward_batch_size: int = 128,
        reward_epochs: int = 50,
        query_sampler: str | QuerySampler = "disagreement",
        teacher: str | Teacher | Callable[[SegmentPairs], np.ndarray] = "oracle",
        teacher_kwargs: dict[str, Any] | None = None,
        query_window: int | None = None,
        state_entropy_k: int = 5,
        reset_critic_updates: int = 100,
        skip_absorbing_pairs: bool = False,
        learned_reward_offset: float | None = None,
        normalize_learned_reward: bool = False,
        state_only_reward: bool = False,
        recent_batch_share: float = 0.0,
        recent_batch_window: int | None = None,
        preferences_path: str | None = None,
        learning_starts: int = 1000,
        fast_update: bool = True,
        manual_backward: bool | str = False,
        replay_buffer_class: type[TeamReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        builders.check_keywords(type(self).__name__, TeamPbrlSAC, kwargs)
        check_manual_backward(manual_backward)  # before the env is built
        if isinstance(env, str) and env in self.policy_aliases:
            raise TypeError(f"TeamPbrlSAC takes the env first: TeamPbrlSAC(env, policy={env!r}), got env={env!r}")
        settings = {name: value for name, value in locals().items() if name in ARGUMENTS}
        parts = builders.build_parts(
            env,
            settings,
            human_policies=human_policies,
            access_budget=access_budget,
            human_after_budget=human_after_budget,
            human_model_kwargs=human_model_kwargs,
            query_sampler=query_sampler,
            teacher=teacher,
            teacher_kwargs=teacher_kwargs,
            preferences_path=preferences_path,
            learning_starts=learning_starts,
            replay_buffer_class=replay_buffer_class,
            seed=kwargs.get("seed"),
        )
        try:
            # What the arguments resolve to (the env's id and human settings, the human's action
            # box, the config, the sampler, the teacher, the action split): see ModelParts.
            vars(self).update(parts.model_attributes())
            #: With ``human_after_budget="bc"``: the behaviour-cloned human (built in ``_setup_model``).
            self.human_model: HumanModel | None = None
            self.last_human_model_fit = None
            self.unlabeled: PreferenceDataset | None = None
            self.preferences_path, self.fast_update = preferences_path, bool(fast_update)
            # The schedule's state, in one dataclass saved with the model (the callback writes it).
            self.schedule = FeedbackSchedule()
            self.preferences: PreferenceDataset | None = None
            self.reward_model: RewardEnsemble | None = None
            buffer_kwargs = dict(replay_buffer_kwargs or {})
            if parts.action_split is not None:
                buffer_kwargs["action_split"] = parts.action_split
            super().__init__(
                policy,
                parts.env,
                learning_starts=learning_starts,
                manual_backward=manual_backward,
                replay_buffer_class=replay_buffer_class or TeamReplayBuffer,
                replay_buffer_kwargs=buffer_kwargs,
                _init_setup_model=False,
                **kwargs,
            )
            if _init_setup_model:
                self._setup_model()
        except Exception:
            if parts.owns_env:  # no half-built model: the env built for it is closed again
                parts.env.close()
            raise

    def _setup_model(self) -> None:
        if self.action_split is None and self.env is not None:
            self.action_split = builders.team_action_split(self.env, self.stored_segment_length)
        self.replay_buffer_kwargs["action_split"] = self.action_split
        # A loaded model keeps its query and teacher random streams (SB3 re-seeds on setup).
        saved_rngs = (getattr(self, "query_rng", None), getattr(getattr(self, "teacher", None), "rng", None))
        super()._setup_model()
        if saved_rngs[0] is not None:
            self.query_rng, self.teacher.rng = saved_rngs
        obs_dim, joint_dim = int(np.prod(self.observation_space.shape)), self.action_split.joint_dim
        reward = {
            "ensemble_size": self.ensemble_size,
            "learning_rate": self.reward_learning_rate,
            "batch_size": self.reward_batch_size,
            "reads_actions": not self.config.state_only_reward,
        }
        self.reward_model = RewardEnsemble(obs_dim, joint_dim, device=self.device, **reward)
        if self.preferences is None:
            self.preferences = PreferenceDataset(self.stored_segment_length, obs_dim, joint_dim, self.margin)
        if self.semi_supervised and self.unlabeled is None:
            self.unlabeled = PreferenceDataset(self.stored_segment_length, obs_dim, joint_dim, self.margin)
        if getattr(self, "query_rng", None) is None:
            self.query_rng = np.random.default_rng(self.seed)
        self.human_model = None
        if self.human_after_budget == "bc":
            self.build_human_model()

    def build_human_model(self) -> HumanModel:
        """Build :attr:`human_model` afresh, unfitted (``human_after_budget="bc"``), with weights
        from a torch RNG of its own (:func:`~sb3_teampref.algorithms.builders.new_human_model`)."""
        obs_dim = int(np.prod(self.observation_space.shape))
        self.human_model = builders.new_human_model(
            obs_dim, self.human_action_space, self.device, self.seed, self.human_model_kwargs
        )
        return self.human_model

    def set_random_seed(self, seed: int | None = None) -> None:
        super().set_random_seed(seed)
        if seed is not None:
            self.query_rng = np.random.default_rng(seed)
            if getattr(self, "teacher", None) is not None:
                self.teacher.seed(seed)

    # ------------------------------------------------------------------ PEBBLE pieces (reset_critic: FastSAC's)
    @property
    def margin(self) -> int:
        """Steps stored at each end of a segment beyond the labelled centre: SURF's ``w``, else 0."""
        return self.config.margin

    @property
    def stored_segment_length(self) -> int:
        """Steps per stored segment: ``segment_length + 2 * margin``."""
        return self.config.stored_segment_length

    @property
    def labels_left(self) -> int:
        """Labels that may still be queried."""
        return self.max_labels - self.labels_queried

    def learn_reward(self) -> dict[str, Any]:
        """Steps 3 and 4 of a feedback session, run only here (for a session and for the label
        recovery): train the reward model on every label so far (Bradley-Terry; with SURF, on
        the unlabeled pairs too), then relabel the whole buffer (mean and std, for RUNE's bonus).

        :return: the reward model's training statistics (``loss``, ``accuracy``, ``epochs``, ...),
            with the wall seconds of the training (``reward_train_seconds``) and of the
            relabeling (``relabel_seconds``).
        """
        clock = time.perf_counter()
        surf = self.surf if self.semi_supervised else None
        stats = self.reward_model.train_on(self.preferences, max_epochs=self.reward_epochs, surf=surf, unlabeled=self.unlabeled)
        train_seconds = time.perf_counter() - clock
        buffer = self.replay_buffer
        buffer.relabel(self.reward_model.predict_mean_std)
        if self.config.normalize_learned_reward:
            self.schedule.reward_scale = normalising_scale(buffer.rewards[: buffer.n_stored])
            if buffer.reward_source is not None:
                buffer.reward_source.set_scale(self.schedule.reward_scale)
            stats["reward_scale"] = self.schedule.reward_scale
        return {**stats, "reward_train_seconds": train_seconds, "relabel_seconds": time.perf_counter() - clock - train_seconds}

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "TeamPbrlSAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> TeamPbrlSAC:
        """SAC's ``learn()`` with the reward-model callback in front of the user's callbacks; warns
        when the run ends before the first feedback session (``warn_if_no_session``)."""
        reward_model_callback.warn_if_no_session(self, total_timesteps, reset_num_timesteps)
        user = callback if isinstance(callback, list) else ([] if callback is None else [callback])
        user = [c if isinstance(c, BaseCallback) else ConvertCallback(c) for c in user]
        return super().learn(
            total_timesteps,
            callback=CallbackList([RewardModelCallback(verbose=self.verbose), *user]),
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def recover_labels(self, path: str | Path) -> int:
        """Take back the labels a crash left only in the label file ``path``, after a resume
        (:func:`~sb3_teampref.algorithms.label_recovery.recover_labels`): the queries recovered."""
        return label_recovery.recover_labels(self, path)

    def recover_answers(self) -> int:
        """Take back the answers a crash left only in the teacher's journal, after a resume
        (:func:`~sb3_teampref.algorithms.label_recovery.recover_answers`): the queries added."""
        return label_recovery.recover_answers(self)

    # ------------------------------------------------------------------ evaluation
    def make_eval_env(self) -> gym.Env:
        """An evaluation env: the same domain and human policies, always with full access
        (:func:`~sb3_teampref.algorithms.builders.make_eval_env`)."""
        return builders.make_eval_env(self.team_env_id, self.human_policies)

    def evaluate_team(self, n_eval_episodes: int = 10, deterministic: bool = True) -> tuple[float, float]:
        """Mean and std of the true team return with the real human policy (full access)."""
        with closing(self.make_eval_env()) as env:
            mean, std = evaluate_policy(self, env, n_eval_episodes=n_eval_episodes, deterministic=deterministic, warn=False)
        return float(mean), float(std)

    # ------------------------------------------------------------------ save / load
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "reward_model", "human_model"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        human = ["human_model", "human_model.optimizer"] if getattr(self, "human_model", None) is not None else []
        return [*state_dicts, "reward_model", "reward_model.optimizer", *human], variables

    @classmethod
    def load(cls, path, env=None, device="auto", custom_objects=None, print_system_info=False, force_reset=True, **kwargs):
        """SB3's ``load``; without an ``env``, a model built from an id (or on an env or VecEnv
        made from a registered id) rebuilds its team env, with as many sub-envs as it had."""
        model = super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        if model.env is None and model.team_env_id is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model.set_env(builders.rebuild_team_env(model), force_reset=force_reset)
        return model


def _view(of: str, name: str) -> property:
    return property(lambda self: getattr(getattr(self, of), name), doc=f"``model.{of}.{name}`` (read-only).")


# The settings and the schedule's state read as attributes: model.segment_length is
# model.config.segment_length (see PbrlConfig), model.feedback_sessions model.schedule.sessions.
for _name in CONFIG_FIELDS:
    setattr(TeamPbrlSAC, _name, _view("config", _name))
for _name, _field in SCHEDULE_VIEWS.items():
    setattr(TeamPbrlSAC, _name, _view("schedule", _field))
