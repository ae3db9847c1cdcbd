"""``TeamPbrlSAC``: SAC for the AI agent of a human-AI team, trained from preferences only.

PEBBLE (Lee et al. 2021) adapted to human-AI teams as in the paper's Algorithm 1: the AI agent
never sees the env reward; a reward model learned from a teacher's preferences between pairs of
joint-behaviour segments replaces it. The feedback schedule lives in
:class:`~sb3_teampref.algorithms.reward_model_callback.RewardModelCallback`, the transitions and
their relabeling in :class:`~sb3_teampref.data.buffers.TeamReplayBuffer`.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import inspect
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium.envs.registration import EnvSpec
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.fast_sac import FastSAC
from sb3_teampref.algorithms.pbrl_config import (
    CONFIG_FIELDS,
    METHOD_SEGMENT_LENGTH,
    METHODS,
    PBRL_DEFAULTS,
    TEACHER_DEFAULTS,
    PbrlConfig,
    check_positive_int,
)
from sb3_teampref.algorithms.reward_model_callback import FeedbackSchedule, RewardModelCallback
from sb3_teampref.data.buffers import TeamReplayBuffer
from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs
from sb3_teampref.envs.registry import DOMAINS, domain_human_policies, env_family, make_env, resolve_env_id
from sb3_teampref.envs.team_env import (
    ActionSplit,
    TeamEnv,
    check_access_budget,
    check_human_after_budget,
    check_no_human_settings,
)
from sb3_teampref.feedback.query_samplers import QuerySampler, make_query_sampler
from sb3_teampref.feedback.teachers import TEACHERS, Teacher, make_teacher
from sb3_teampref.humans.human_model import HumanModel, HumanModelFit
from sb3_teampref.humans.policies import HumanPolicySpec
from sb3_teampref.rewards.reward_model import RewardEnsemble
from sb3_teampref.rewards.surf import SurfConfig

__all__ = ["METHODS", "METHOD_SEGMENT_LENGTH", "PBRL_DEFAULTS", "TeamPbrlSAC", "eval_env_kwargs", "team_env_kwargs"]

#: Attributes that held the schedule's state before :class:`FeedbackSchedule` -> its fields.
_LEGACY_SCHEDULE = {
    "feedback_started": "started",
    "feedback_sessions": "sessions",
    "labels_queried": "labels_queried",
    "next_feedback_step": "next_step",
    "feedback_seconds": "seconds",
    "last_session_stats": "last_session",
}


def team_env_kwargs(
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
    access_budget: float | None = None,
    human_after_budget: str = "random",
) -> dict[str, Any]:
    """The ``gym.make`` kwargs of a registered team env with these human settings.

    :param human_policies: the human policy or policies (``None``: the domain's default, left out).
    :param access_budget: the access budget (``None``: the domain's default, left out).
    :param human_after_budget: who acts for the human once the budget is spent (``"random"``,
        the default, is left out).
    :return: the kwargs, e.g. ``{"human_policies": "flexible", "access_budget": 1.0}``.
    """
    kwargs: dict[str, Any] = {}
    if human_policies is not None:
        kwargs["human_policies"] = human_policies
    if access_budget is not None:
        kwargs["access_budget"] = access_budget
    if human_after_budget != "random":
        kwargs["human_after_budget"] = human_after_budget
    return kwargs


def eval_env_kwargs(human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None) -> dict[str, Any]:
    """The ``gym.make`` kwargs of a team's evaluation env: the real human, always with full access.

    What :meth:`TeamPbrlSAC.make_eval_env` builds (and so what a grid cell evaluates with).

    :param human_policies: the team's human policy or policies (``None``: the domain's default).
    :return: the kwargs, with ``access_budget=1.0``.
    """
    return team_env_kwargs(human_policies, access_budget=1.0)


class TeamPbrlSAC(FastSAC):
    """SAC on a preference-learned reward for the AI agent of a human-AI team (PEBBLE).

    :param env: a team env id (``"MAHalfCheetah"`` or ``"MAHalfCheetah-v0"``), a
        :class:`~sb3_teampref.TeamEnv` (possibly wrapped) or a VecEnv of them. Any other
        Gymnasium id with a ``Box`` action space (``"HalfCheetah-v5"``), or an env instance
        that is no team env, is a single-agent team (``TeamEnv(env)``): no human, the AI agent
        controls every action dimension, the same PbRL on the whole action; the human
        arguments below do not apply and are refused. A VecEnv of single agents:
        ``make_vec_env(env_id, wrapper_class=TeamEnv)``.
    :param policy: SAC policy (``"MlpPolicy"``); SAC's networks keep SB3's defaults.
    :param method: ``"pebble"``, ``"surf"`` or ``"rune"`` (:data:`METHODS`): presets of the
        switches below and of the segment length (Tables 7, 8: SURF 15, RUNE 20 on MA Highway).
    :param exploration_bonus: RUNE's bonus on or off (default: from ``method``).
    :param semi_supervised: SURF's semi-supervised learning with temporal cropping on or off
        (default: from ``method``).
    :param surf_mu: SURF's unlabeled-to-labelled batch ratio (Table 7: 4).
    :param surf_tau: SURF's pseudo-label confidence threshold (0.95).
    :param surf_lambda: SURF's unlabeled loss weight (1).
    :param surf_crop: SURF's crop half-range ``w`` (5): segments are stored ``2w`` longer.
    :param surf_unlabeled_per_query: unlabeled pairs kept per labelled query (10).
    :param rune_beta0: RUNE's initial bonus weight ``beta_0`` (Table 8: 0.05).
    :param rune_decay: RUNE's decay ``rho``: ``beta_t = beta_0 (1 - rho)^t`` (1e-5).
    :param human_policies: only when ``env`` is a team env id (a single-agent team has no human:
        none of the four human arguments applies): the human policy or policies (Human
        Flexibility: one drawn per episode). Default: the domain's first shipped oracle,
        i.e. Specified Orchestration. ``"flexible"``: the domain's three shipped oracles.
    :param access_budget: only when ``env`` is an id: the access budget ``H_B`` in ``[0, 1]``,
        the share of the ``learn()`` timesteps during which the human policy acts.
    :param human_after_budget: only when ``env`` is an id (else the env's own setting is used):
        who acts for the human once the budget is spent, ``"random"`` (uniform random actions,
        the paper) or ``"bc"``: :attr:`human_model`, an MLP behaviour-cloned on the buffer's
        oracle-sourced (observation, human action) pairs, refitted at every feedback session
        while access lasts and a last time right before the first step without access.
    :param human_model_kwargs: with ``"bc"``: :class:`~sb3_teampref.humans.human_model.HumanModel`
        arguments (``net_arch``, ``learning_rate``, ``batch_size``, ``gradient_steps``,
        ``holdout_share``).
    :param segment_length: steps per queried segment (Table 6: 50 MuJoCo, 30 Highway).
    :param feedback_freq: env steps between feedback sessions, ``K`` (10 000 / 500 in Table 6;
        the MA Highway default is 3 000, which spreads the 800 labels over 100k steps:
        :data:`~sb3_teampref.algorithms.pbrl_config.PBRL_DEFAULTS`).
    :param queries_per_session: queries per session, ``M`` (14 / 25).
    :param max_labels: total label budget (1 400 / 800).
    :param unsupervised_steps: PEBBLE pre-training steps after the seed phase (5 000 / 1 000).
    :param ensemble_size: reward-model ensemble members (3).
    :param reward_learning_rate: reward-model Adam learning rate (3e-4).
    :param reward_batch_size: labelled pairs per reward-model step (128).
    :param reward_epochs: max reward-model epochs per session; training stops early once
        training accuracy exceeds 0.97 (B-Pref's scripts: 50).
    :param query_sampler: ``"uniform"``, ``"disagreement"``, ``"entropy"``, ``"kcenter"``,
        ``"kcenter_disagreement"``, ``"kcenter_entropy"`` or a
        :class:`~sb3_teampref.feedback.query_samplers.QuerySampler`. The first session is
        always uniform.
    :param teacher: a B-Pref teacher preset (``"oracle"``, ``"noisy"``, ``"mistake"``,
        ``"skip"``, ``"equal"``, ``"myopic"``), ``"web"`` (a person labels in the browser:
        :class:`~sb3_teampref.feedback.web.WebTeacher`), a
        :class:`~sb3_teampref.feedback.teachers.Teacher`, or a callable ``queries -> labels``.
    :param teacher_kwargs: parameters overriding the preset's, e.g. ``{"eps_mistake": 0.2}``;
        for ``"web"`` the WebTeacher's, e.g. ``{"timeout": 600, "labels_dir": "labels"}``. A
        scripted preset takes the domain family's defaults first
        (:data:`~sb3_teampref.algorithms.pbrl_config.TEACHER_DEFAULTS`: on MA Highway, exact
        ties labelled 0.5; ``{"ties": "random"}`` is the paper's coin flip).
    :param query_window: queries come from the most recent ``query_window`` transitions, over
        all envs (default: 100 episodes of the env's time limit per env, as B-Pref keeps).
    :param state_entropy_k: the k of the k-NN state entropy (5).
    :param reset_critic_updates: gradient steps right after the critic reset (B-Pref: 100).
    :param skip_absorbing_pairs: never query a pair of two segments that both lie wholly in an
        absorbing state (MA Highway's crash, ``info["absorbing"]``; the pair ties exactly, and a
        person shown two crashed cars would say "equal"); the candidates are drawn uniformly
        among the other pairs. Off by default (the paper, B-Pref).
    :param preferences_path: if set, the labelled dataset is written to this ``.npz`` after
        every session, so no crash loses labels.
    :param learning_starts: random seed steps (B-Pref: 1 000).
    :param fast_update: SAC's gradient steps run as :class:`~sb3_teampref.FastSAC`'s (the same
        update as SB3's ``SAC.train()``, computed faster, with fused Adam); ``False``: SB3's own
        ``SAC.train()`` and optimisers.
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
        preferences_path: str | None = None,
        learning_starts: int = 1000,
        fast_update: bool = True,
        replay_buffer_class: type[TeamReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        self._check_keywords(kwargs)
        if isinstance(env, str) and env in self.policy_aliases:
            raise TypeError(f"TeamPbrlSAC takes the env first: TeamPbrlSAC(env, policy={env!r}), got env={env!r}")
        # ---- validate everything cheap before any env or network is built
        if access_budget is not None:
            check_access_budget(access_budget)
        if human_after_budget is not None:
            check_human_after_budget(human_after_budget, 1.0 if access_budget is None else access_budget)
        self._check_human_model_kwargs(human_model_kwargs)
        if not (env is None or isinstance(env, (str, gym.Env, VecEnv))):
            raise TypeError(f"env must be a team env id, a TeamEnv (possibly wrapped) or a VecEnv of them, got {env!r}")
        self.team_env_id: str | None = resolve_env_id(env) if isinstance(env, str) else None
        builds_env = self.team_env_id is not None
        if builds_env and self.team_env_id not in DOMAINS:  # a single-agent team: no human settings
            check_no_human_settings(human_policies, access_budget, human_after_budget, where=self.team_env_id)
            if human_model_kwargs:
                raise ValueError(
                    f"human_model_kwargs={human_model_kwargs} need a human, but {self.team_env_id} is a single-agent team"
                )
        if (
            isinstance(env, gym.Env)
            and isinstance(env.action_space, gym.spaces.Box)
            and self._env_attr(env, "action_split", None) is None
        ):
            env = TeamEnv(env)  # an env that is no team env: a single-agent team
        if env is not None and not isinstance(env, str) and (human_policies, access_budget, human_after_budget) != (None,) * 3:
            raise ValueError(
                "human_policies, access_budget and human_after_budget are TeamPbrlSAC arguments only when env is an id; "
                "for an env instance, pass them to TeamEnv / gym.make instead"
            )
        if env is not None and not builds_env and (spec := self._domain_spec(env)) is not None:
            # An instance of a registered domain (gym.make, rl_zoo3): keep its id and human
            # settings, so that load() and evaluate_team() can rebuild it.
            self.team_env_id = spec.id
            human_policies, access_budget = spec.kwargs.get("human_policies"), spec.kwargs.get("access_budget")
        if self.team_env_id in DOMAINS:
            domain_human_policies(self.team_env_id, human_policies)  # e.g. "flexible" on a one-oracle domain
        family = env_family(self.team_env_id) if self.team_env_id is not None else "mujoco"
        surf = SurfConfig(mu=surf_mu, tau=surf_tau, lam=surf_lambda, crop=surf_crop, unlabeled_per_query=surf_unlabeled_per_query)
        config = PbrlConfig.resolve(
            method,
            family,
            exploration_bonus=exploration_bonus,
            semi_supervised=semi_supervised,
            surf=surf,
            segment_length=segment_length,
            feedback_freq=feedback_freq,
            queries_per_session=queries_per_session,
            max_labels=max_labels,
            unsupervised_steps=unsupervised_steps,
            rune_beta0=rune_beta0,
            rune_decay=rune_decay,
            ensemble_size=ensemble_size,
            reward_learning_rate=reward_learning_rate,
            reward_batch_size=reward_batch_size,
            reward_epochs=reward_epochs,
            query_window=query_window,
            state_entropy_k=state_entropy_k,
            reset_critic_updates=reset_critic_updates,
            skip_absorbing_pairs=skip_absorbing_pairs,
        )
        check_positive_int("learning_starts", learning_starts, allow_zero=True)
        if replay_buffer_class is not None and not issubclass(replay_buffer_class, TeamReplayBuffer):
            raise TypeError(f"replay_buffer_class must subclass TeamReplayBuffer, got {replay_buffer_class.__name__}")
        sampler = make_query_sampler(query_sampler)
        if isinstance(teacher, str) and teacher in TEACHERS:  # a scripted preset: the family's defaults first
            teacher_kwargs = {**TEACHER_DEFAULTS[family], **(teacher_kwargs or {})}
        teacher_obj = make_teacher(teacher, seed=kwargs.get("seed"), **(teacher_kwargs or {}))

        self.human_policies = human_policies
        self.access_budget = access_budget
        self.human_after_budget = human_after_budget or "random"
        if builds_env and human_model_kwargs and self.human_after_budget != "bc":
            raise ValueError(f"human_model_kwargs={human_model_kwargs} apply only with human_after_budget='bc'")
        if preferences_path is not None and (Path(preferences_path).is_dir() or not Path(preferences_path).parent.is_dir()):
            raise ValueError(
                f"preferences_path={str(preferences_path)!r} must be a file in an existing folder (the labels are written there)"
            )
        if builds_env:
            env = self._make_team_env()
        try:
            action_split = self._check_env(env, config.stored_segment_length) if env is not None else None
            #: The human's action box (the human model's output range).
            self.human_action_space: gym.spaces.Box | None = None
            if env is not None:
                self.human_after_budget = self._env_attr(env, "human_after_budget", "random")
                self.human_action_space = self._env_attr(env, "human_action_space", None)
                if human_model_kwargs and self.human_after_budget != "bc":
                    raise ValueError(
                        f"human_model_kwargs={human_model_kwargs} apply only with human_after_budget='bc', "
                        f"but the env has human_after_budget={self.human_after_budget!r}"
                    )
            self.human_model_kwargs = dict(human_model_kwargs or {})
            #: With ``human_after_budget="bc"``: the behaviour-cloned human (built in ``_setup_model``).
            self.human_model: HumanModel | None = None
            self.last_human_model_fit: HumanModelFit | None = None

            #: The preference-learning settings, resolved and checked (frozen; saved with the model).
            self.config = config
            self.unlabeled: PreferenceDataset | None = None
            self.query_sampler = sampler
            self.teacher = teacher_obj
            self.preferences_path = preferences_path
            self.fast_update = bool(fast_update)
            self.action_split = action_split
            # The schedule's state, in one dataclass saved with the model (the callback writes it).
            self.schedule = FeedbackSchedule()
            self.preferences: PreferenceDataset | None = None
            self.reward_model: RewardEnsemble | None = None

            buffer_kwargs = dict(replay_buffer_kwargs or {})
            if action_split is not None:
                buffer_kwargs["action_split"] = action_split
            super().__init__(
                policy,
                env,
                learning_starts=learning_starts,
                replay_buffer_class=replay_buffer_class or TeamReplayBuffer,
                replay_buffer_kwargs=buffer_kwargs,
                _init_setup_model=False,
                **kwargs,
            )
            if _init_setup_model:
                self._setup_model()
        except Exception:
            # No half-built model: the env this constructor made is closed again.
            if builds_env:
                env.close()
            raise

    # ------------------------------------------------------------------ construction helpers
    def _check_keywords(self, kwargs: dict[str, Any]) -> None:
        """Raise a ``TypeError`` naming this class and the closest argument for an unknown keyword.

        :param kwargs: the keywords passed on to the base class (SB3's ``SAC``).
        """
        base = inspect.signature(super().__init__).parameters
        if any(p.kind is p.VAR_KEYWORD for p in base.values()):
            return  # the base takes any keyword: nothing to check against
        known = [name for name in (*inspect.signature(TeamPbrlSAC.__init__).parameters, *base) if name not in ("self", "kwargs")]
        for key in kwargs:
            if key not in base:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise TypeError(f"{type(self).__name__}() got an unexpected keyword argument {key!r}{hint}")

    @staticmethod
    def _check_human_model_kwargs(human_model_kwargs: Any) -> None:
        """Raise a ``TypeError`` naming an argument :class:`HumanModel` does not take."""
        if human_model_kwargs is None:
            return
        if not isinstance(human_model_kwargs, dict):
            raise TypeError(f"human_model_kwargs must be a dict, got {human_model_kwargs!r}")
        known = [n for n in inspect.signature(HumanModel.__init__).parameters if n not in ("self", "obs_dim", "action_space")]
        known = [n for n in known if n not in ("device", "seed")]  # the model's own
        for key in human_model_kwargs:
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; it takes {known}"
                raise TypeError(f"human_model_kwargs got an unknown HumanModel argument {key!r}{hint}")

    @staticmethod
    def _env_attr(env: gym.Env | VecEnv, name: str, default: Any) -> Any:
        """An attribute of the (first) team env, through wrappers and VecEnvs."""
        try:
            return env.get_attr(name)[0] if isinstance(env, VecEnv) else env.get_wrapper_attr(name)
        except AttributeError:
            return default

    def _make_team_env(
        self, access_budget: float | None = None, n_envs: int = 1, human_after_budget: str | None = None
    ) -> gym.Env | VecEnv:
        """The model's team env from its id and human settings.

        :param access_budget: overrides the model's access budget (evaluation: 1.0).
        :param human_after_budget: overrides the model's (evaluation: ``"random"``, never used
            with full access).
        :param n_envs: more than 1: a ``DummyVecEnv`` of that many (as ``make_vec_env``).
        """
        if self.team_env_id not in DOMAINS:  # a single-agent team: no human settings
            if n_envs > 1:
                return make_vec_env(self.team_env_id, n_envs=n_envs, wrapper_class=TeamEnv)
            return make_env(self.team_env_id)
        budget = self.access_budget if access_budget is None else access_budget
        after = getattr(self, "human_after_budget", "random") if human_after_budget is None else human_after_budget
        kwargs = team_env_kwargs(self.human_policies, budget, after)
        if n_envs > 1:
            return make_vec_env(self.team_env_id, n_envs=n_envs, env_kwargs=kwargs)
        return gym.make(self.team_env_id, **kwargs)

    @staticmethod
    def _domain_spec(env: gym.Env | VecEnv) -> EnvSpec | None:
        """The spec of an env made from a registered domain id (``gym.make``, rl_zoo3), or of a
        single-agent team on a registered id (``make_env``), else None."""
        try:
            spec = env.get_attr("spec")[0] if isinstance(env, VecEnv) else env.spec
            split = env.get_attr("action_split")[0] if isinstance(env, VecEnv) else env.get_wrapper_attr("action_split")
        except (AttributeError, IndexError):
            return None
        if spec is None:
            return None
        single_agent = spec.id not in DOMAINS and spec.id in gym.registry and not split.has_human
        return spec if spec.id in DOMAINS or single_agent else None

    @staticmethod
    def _check_env(env: gym.Env | VecEnv, segment_length: int) -> ActionSplit:
        """The env's action split; clear errors for non-team envs and too long segments."""
        if isinstance(env, VecEnv):
            try:
                splits = env.get_attr("action_split")
            except AttributeError:
                raise TypeError(
                    f"TeamPbrlSAC needs a VecEnv of TeamEnvs, got {env}; for single agents: "
                    "make_vec_env(env_id, wrapper_class=TeamEnv)"
                ) from None
            spec = env.get_attr("spec")[0]
        else:
            try:
                splits = [env.get_wrapper_attr("action_split")]
            except AttributeError:
                splits = [None]
            spec = env.spec
        if splits[0] is None:
            raise TypeError(f"TeamPbrlSAC needs a TeamEnv (or a registered team env id), got {env}")
        limit = getattr(spec, "max_episode_steps", None)
        if limit is not None and segment_length > limit:
            raise ValueError(f"segment_length={segment_length} is longer than the episode limit of {limit} steps")
        return splits[0]

    def _setup_model(self) -> None:
        # A model saved before the settings were one PbrlConfig kept them as attributes.
        legacy_config = {name: self.__dict__.pop(name) for name in CONFIG_FIELDS if name in self.__dict__}
        if legacy_config:
            self.config = dataclasses.replace(self.config, **legacy_config)
        # A model saved before the schedule was one dataclass kept its counters as attributes.
        legacy = {new: self.__dict__.pop(old) for old, new in _LEGACY_SCHEDULE.items() if old in self.__dict__}
        if legacy:
            self.schedule = FeedbackSchedule(**legacy)
        for dataset in (getattr(self, "preferences", None), getattr(self, "unlabeled", None)):
            if dataset is not None and "margin" not in vars(dataset):  # pickled before the margin was kept
                dataset.margin = self.margin
        if self.action_split is None and self.env is not None:
            self.action_split = self._check_env(self.env, self.stored_segment_length)
        self.replay_buffer_kwargs["action_split"] = self.action_split
        # A loaded model keeps its query and teacher random streams (SB3 re-seeds on setup).
        saved_rngs = (getattr(self, "query_rng", None), getattr(getattr(self, "teacher", None), "rng", None))
        super()._setup_model()
        if saved_rngs[0] is not None:
            self.query_rng, self.teacher.rng = saved_rngs
        obs_dim = int(np.prod(self.observation_space.shape))
        self.reward_model = RewardEnsemble(
            obs_dim,
            self.action_split.joint_dim,
            ensemble_size=self.ensemble_size,
            learning_rate=self.reward_learning_rate,
            batch_size=self.reward_batch_size,
            device=self.device,
        )
        if self.preferences is None:
            self.preferences = PreferenceDataset(self.stored_segment_length, obs_dim, self.action_split.joint_dim, self.margin)
        if self.semi_supervised and self.unlabeled is None:
            self.unlabeled = PreferenceDataset(self.stored_segment_length, obs_dim, self.action_split.joint_dim, self.margin)
        if getattr(self, "query_rng", None) is None:
            self.query_rng = np.random.default_rng(self.seed)
        self.human_model = None
        if self.human_after_budget == "bc":
            self.build_human_model()

    def build_human_model(self) -> HumanModel:
        """Build :attr:`human_model` afresh, unfitted (``human_after_budget="bc"``).

        Its initial weights come from a torch RNG of its own (seeded with the run's seed), so
        SAC's and the reward model's draws are those of the same seed with random actions after
        the budget: the two conditions are the same run until the budget step (which a grid's
        fork at the budget step relies on: :mod:`sb3_teampref.experiments.fork`).
        """
        obs_dim = int(np.prod(self.observation_space.shape))
        with th.random.fork_rng(devices=[]):
            if self.seed is not None:
                th.manual_seed(self.seed)
            self.human_model = HumanModel(
                obs_dim, self.human_action_space, device=self.device, seed=self.seed, **self.human_model_kwargs
            )
        return self.human_model

    def set_random_seed(self, seed: int | None = None) -> None:
        super().set_random_seed(seed)
        if seed is not None:
            self.query_rng = np.random.default_rng(seed)
            if getattr(self, "teacher", None) is not None:
                self.teacher.seed(seed)

    # ------------------------------------------------------------------ PEBBLE pieces
    # ------------------------------------------------------------------ the schedule's state
    @property
    def feedback_started(self) -> bool:
        """Whether the first feedback session has taken place (``schedule.started``)."""
        return self.schedule.started

    @property
    def feedback_sessions(self) -> int:
        """Feedback sessions so far (``schedule.sessions``)."""
        return self.schedule.sessions

    @property
    def labels_queried(self) -> int:
        """Queries asked so far, skipped ones included (``schedule.labels_queried``)."""
        return self.schedule.labels_queried

    @property
    def next_feedback_step(self) -> int:
        """The global env step of the next session (``schedule.next_step``)."""
        return self.schedule.next_step

    @property
    def feedback_seconds(self) -> float:
        """Wall seconds spent in feedback sessions (``schedule.seconds``)."""
        return self.schedule.seconds

    @property
    def last_session_stats(self) -> dict[str, Any]:
        """The last session's statistics (``schedule.last_session``)."""
        return self.schedule.last_session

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

    def reset_critic(self) -> None:
        """Re-initialise the critic, its target and its optimiser; keep the actor (PEBBLE).

        Built as SB3's ``SACPolicy._build`` builds them: with ``share_features_extractor`` the
        new critic uses the actor's features extractor and does not optimise it.
        """
        policy = self.policy
        if policy.share_features_extractor:
            policy.critic = policy.make_critic(features_extractor=policy.actor.features_extractor)
            parameters = [p for name, p in policy.critic.named_parameters() if "features_extractor" not in name]
        else:
            policy.critic = policy.make_critic(features_extractor=None)
            parameters = list(policy.critic.parameters())
        policy.critic_target = policy.make_critic(features_extractor=None)
        policy.critic_target.load_state_dict(policy.critic.state_dict())
        policy.critic.optimizer = policy.optimizer_class(
            parameters, lr=self.lr_schedule(self._current_progress_remaining), **policy.optimizer_kwargs
        )
        policy.critic_target.set_training_mode(False)
        self._create_aliases()

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "TeamPbrlSAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> TeamPbrlSAC:
        """SAC's ``learn()`` with the reward-model callback in front of the user's callbacks.

        Warns when the run ends before the first feedback session: it would query no labels.
        """
        end = total_timesteps + (0 if reset_num_timesteps else self.num_timesteps)
        first_session = self.learning_starts + self.unsupervised_steps
        if not self.feedback_started and end < first_session:
            warnings.warn(
                f"{type(self).__name__}.learn({total_timesteps}) ends at step {end}, before the first feedback "
                f"session at step {first_session} (learning_starts={self.learning_starts} + "
                f"unsupervised_steps={self.unsupervised_steps}): no labels will be queried and the reward "
                f"model stays untrained; learn for at least {first_session} steps or lower those two",
                UserWarning,
                stacklevel=2,
            )
        user = callback if isinstance(callback, list) else ([] if callback is None else [callback])
        user = [c if isinstance(c, BaseCallback) else ConvertCallback(c) for c in user]
        reward_cb = RewardModelCallback(verbose=self.verbose)
        return super().learn(
            total_timesteps,
            callback=CallbackList([reward_cb, *user]),
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def recover_labels(self, path: str | Path) -> int:
        """Take back the labels a crash left only in the label file, after a resume.

        ``preferences_path`` is written at every session, a checkpoint (``save``) only later, so
        a run killed in between resumes from a model without its last sessions' labels. This
        adds them to :attr:`preferences` (the file must start with the model's own labels),
        counts them against the label budget (skipped queries, stored with label ``NaN``,
        included), moves the schedule past their sessions, retrains the reward model on every
        label and relabels the buffer. When the first session with a label is among them,
        pre-training ends here and the critic is reset (its ``reset_critic_updates`` are left to
        SAC's regular updates); when every query so far was skipped, pre-training goes on, as
        after such a session. SURF's unlabeled pairs of those sessions are not in the file and
        stay lost.

        :param path: the label file (``preferences_path``).
        :return: the number of queries recovered, skipped ones included (0 when the file holds
            nothing new).
        :raises ValueError: when the file's first labels are not this model's (another run).
        """
        saved, own = PreferenceDataset.load(path), self.preferences
        n = len(own)
        if len(saved) <= n:
            return 0
        same_start = np.array_equal(saved.labels[:n], own.labels, equal_nan=True) and np.array_equal(
            saved.observations[:n], own.observations
        )
        if saved.margin != own.margin or saved.observations.shape[2:] != own.observations.shape[2:] or not same_start:
            raise ValueError(f"{path}: its first {n} labels are not this model's, so it is the label file of another run")
        return self._take_back(saved, len(np.unique(saved.session[n:])))

    def recover_answers(self) -> int:
        """Take back the answers a crash left only in the teacher's journal, after a resume.

        A :class:`~sb3_teampref.feedback.web.WebTeacher` journals each answer the moment it is
        given, and writes each session's segments when the session opens, so a run killed
        mid-session (or between a session's end and its label file) leaves answers that neither
        the checkpoint nor the label file holds. :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint` calls this
        after :meth:`recover_labels`: the journal's finished sessions from :attr:`feedback_sessions`
        on (of this model's own runs; :mod:`sb3_teampref.feedback.recovery`) are added to
        :attr:`preferences` on their own segments, as :meth:`recover_labels` adds a label file's;
        the session training died in is kept by the teacher and re-opened when the schedule
        reaches it (:meth:`Teacher.pending_queries`): the same segments, the answers given filled
        in, only the others asked. Its queries count against the budget once it ends, as any
        session's. A scripted teacher keeps no journal: nothing happens.

        :return: the number of queries added now, skipped ones included.
        :raises FileNotFoundError: for a journal session whose segments file is missing, naming it.
        """
        finished = self.teacher.recover_sessions(self.feedback_sessions, self.margin)
        if not finished:
            return 0
        saved = copy.deepcopy(self.preferences)
        for session in finished:
            saved.add(session.queries, session.labels, session=session.session)
        return self._take_back(saved, len(finished))

    def _take_back(self, saved: PreferenceDataset, sessions: int) -> int:
        """Make ``saved`` (the model's labels, then ``sessions`` later sessions') the model's own.

        Counts the new queries against the label budget, moves the schedule past their sessions,
        retrains the reward model on every label and relabels the buffer (see :meth:`recover_labels`).
        """
        n = len(self.preferences)
        self.preferences = saved
        schedule = self.schedule
        schedule.labels_queried += len(saved) - n
        schedule.sessions += sessions
        if schedule.started:
            schedule.next_step += sessions * self.feedback_freq
        elif saved.n_labelled == 0:  # every query so far was skipped: pre-training goes on
            schedule.next_step = max(schedule.next_step, self.num_timesteps) + sessions * self.feedback_freq
            return len(saved) - n
        else:  # the first session with a label was among them: pre-training is over, the critic is reset
            first = max(self.learning_starts + self.unsupervised_steps, self.num_timesteps)
            schedule.started, schedule.next_step = True, first + sessions * self.feedback_freq
            self.reset_critic()
        self.reward_model.train_on(
            saved,
            max_epochs=self.reward_epochs,
            surf=self.surf if self.semi_supervised else None,
            unlabeled=self.unlabeled,
        )
        self.replay_buffer.relabel(self.reward_model.predict_mean_std)
        return len(saved) - n

    # ------------------------------------------------------------------ evaluation
    def make_eval_env(self) -> gym.Env:
        """An evaluation env: the same domain and human policies, always with full access (a
        single-agent team: ``TeamEnv(gym.make(env_id))``)."""
        if self.team_env_id is None:
            raise ValueError("This model was built on an env instance: pass your own evaluation env")
        return make_env(self.team_env_id, **eval_env_kwargs(self.human_policies))

    def evaluate_team(self, n_eval_episodes: int = 10, deterministic: bool = True) -> tuple[float, float]:
        """Mean and std of the true team return with the real human policy (full access)."""
        env = self.make_eval_env()
        try:
            mean, std = evaluate_policy(self, env, n_eval_episodes=n_eval_episodes, deterministic=deterministic, warn=False)
        finally:
            env.close()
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
        model = super().load(
            path,
            env=env,
            device=device,
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
        if model.env is None and model.team_env_id is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model.set_env(model._make_team_env(n_envs=model.n_envs), force_reset=force_reset)
        return model


def _config_view(name: str) -> property:
    return property(lambda self: getattr(self.config, name), doc=f"``model.config.{name}`` (read-only: see :class:`PbrlConfig`).")


# The settings read as attributes, as before they were one config: model.segment_length, ...
for _name in CONFIG_FIELDS:
    setattr(TeamPbrlSAC, _name, _config_view(_name))
