"""What :class:`~sb3_teampref.TeamPbrlSAC`'s arguments build: the team env, the settings, the teacher.

``TeamPbrlSAC.__init__`` only stores what :func:`build_parts` returns, as sb3-contrib's TQC
stores its settings. :func:`build_parts` checks every cheap argument first, with a message that
names it, then resolves the env (an id, a team env, any other Gymnasium env as a single-agent
team, or a VecEnv of them), the :class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig`, the
query sampler and the teacher, and builds the team env last: a bad value costs no env. The
helpers here also rebuild a model's env (:func:`rebuild_team_env`, used by ``TeamPbrlSAC.load``),
build its evaluation env (:func:`make_eval_env`, :func:`eval_env_kwargs`) and its
behaviour-cloned human (:func:`new_human_model`).
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium.envs.registration import EnvSpec
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.pbrl_config import TEACHER_DEFAULTS, PbrlConfig, check_positive_int
from sb3_teampref.data.buffers import TeamReplayBuffer
from sb3_teampref.data.preferences import SegmentPairs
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
from sb3_teampref.humans.human_model import HumanModel
from sb3_teampref.humans.policies import HumanPolicySpec

__all__ = [
    "ModelParts",
    "build_parts",
    "check_keywords",
    "constructor_arguments",
    "ends_on_fall",
    "env_attr",
    "eval_env_kwargs",
    "make_eval_env",
    "make_team_env",
    "new_human_model",
    "rebuild_team_env",
    "team_action_split",
    "team_env_kwargs",
]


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


def make_team_env(
    env_id: str,
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
    access_budget: float | None = None,
    human_after_budget: str = "random",
    n_envs: int = 1,
) -> gym.Env | VecEnv:
    """A team env from its id and human settings.

    :param env_id: a registered domain id, or any Gymnasium id (a single-agent team: no human
        settings apply).
    :param human_policies: the human policy or policies (``None``: the domain's default).
    :param access_budget: the access budget (``None``: the domain's default).
    :param human_after_budget: who acts for the human once the budget is spent.
    :param n_envs: more than 1: a ``DummyVecEnv`` of that many (as ``make_vec_env``).
    """
    if env_id not in DOMAINS:  # a single-agent team: no human settings
        if n_envs > 1:
            return make_vec_env(env_id, n_envs=n_envs, wrapper_class=TeamEnv)
        return make_env(env_id)
    kwargs = team_env_kwargs(human_policies, access_budget, human_after_budget)
    if n_envs > 1:
        return make_vec_env(env_id, n_envs=n_envs, env_kwargs=kwargs)
    return gym.make(env_id, **kwargs)


def make_eval_env(team_env_id: str | None, human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None) -> gym.Env:
    """A team's evaluation env (``TeamPbrlSAC.make_eval_env``): the same domain and human
    policies, always with full access (a single-agent team: ``TeamEnv(gym.make(env_id))``).

    :param team_env_id: the model's env id (``None``: it was built on an env instance).
    :param human_policies: the model's human policy or policies.
    :raises ValueError: when ``team_env_id`` is ``None``.
    """
    if team_env_id is None:
        raise ValueError("This model was built on an env instance: pass your own evaluation env")
    return make_env(team_env_id, **eval_env_kwargs(human_policies))


def rebuild_team_env(model: Any) -> gym.Env | VecEnv:
    """A loaded model's team env, rebuilt from its id and human settings, with as many sub-envs
    as it had (``TeamPbrlSAC.load`` without an env).

    :param model: a TeamPbrlSAC with a ``team_env_id``.
    """
    return make_team_env(model.team_env_id, model.human_policies, model.access_budget, model.human_after_budget, model.n_envs)


def new_human_model(
    obs_dim: int, human_action_space: gym.spaces.Box, device: Any, seed: int | None, human_model_kwargs: Mapping[str, Any]
) -> HumanModel:
    """A fresh, unfitted behaviour-cloned human (``human_after_budget="bc"``).

    Its initial weights come from a torch RNG of its own (seeded with the run's seed), so SAC's
    and the reward model's draws are those of the same seed with random actions after the
    budget: the two conditions are the same run until the budget step (which a grid's fork at
    the budget step relies on: :mod:`sb3_teampref.experiments.fork`).

    :param obs_dim: the observation size.
    :param human_action_space: the human's action box.
    :param device: the model's torch device.
    :param seed: the run's seed (``None``: torch's global stream, left as it was).
    :param human_model_kwargs: :class:`~sb3_teampref.humans.human_model.HumanModel` arguments.
    """
    with th.random.fork_rng(devices=[]):
        if seed is not None:
            th.manual_seed(seed)
        return HumanModel(obs_dim, human_action_space, device=device, seed=seed, **human_model_kwargs)


def env_attr(env: gym.Env | VecEnv, name: str, default: Any) -> Any:
    """An attribute of the (first) team env, through wrappers and VecEnvs.

    :param env: the env or VecEnv.
    :param name: the attribute.
    :param default: what an env without it gives.
    """
    try:
        return env.get_attr(name)[0] if isinstance(env, VecEnv) else env.get_wrapper_attr(name)
    except AttributeError:
        return default


def ends_on_fall(env: gym.Env | VecEnv) -> bool:
    """Whether the env's episodes end when the body falls: Gymnasium MuJoCo's
    ``terminate_when_unhealthy`` (Hopper, Walker2d and Ant, so MAHopper, MAWalker and MAAnt).

    Such an env gets ``learned_reward_offset=1.0`` by default
    (:class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig`).

    :param env: the env or VecEnv (its first env is asked).
    """
    return bool(env_attr(env, "_terminate_when_unhealthy", False))


def domain_spec(env: gym.Env | VecEnv) -> EnvSpec | None:
    """The spec of an env made from a registered domain id (``gym.make``, rl_zoo3), or of a
    single-agent team on a registered id (``make_env``), else None.

    :param env: the env or VecEnv.
    """
    try:
        spec = env.get_attr("spec")[0] if isinstance(env, VecEnv) else env.spec
        split = env.get_attr("action_split")[0] if isinstance(env, VecEnv) else env.get_wrapper_attr("action_split")
    except (AttributeError, IndexError):
        return None
    if spec is None:
        return None
    single_agent = spec.id not in DOMAINS and spec.id in gym.registry and not split.has_human
    return spec if spec.id in DOMAINS or single_agent else None


def team_action_split(env: gym.Env | VecEnv, segment_length: int) -> ActionSplit:
    """The env's action split; clear errors for non-team envs and too long segments.

    :param env: a team env (possibly wrapped) or a VecEnv of them.
    :param segment_length: the stored segment length, which the episode limit must hold.
    :raises TypeError: for an env that is no team env.
    :raises ValueError: for segments longer than the episode limit.
    """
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


def constructor_arguments(cls: type) -> list[str]:
    """The named arguments of ``cls``'s constructor, its own first, then those of each base
    class whose ``__init__`` its ``**kwargs`` reach (TeamPbrlSAC's, FastSAC's, SB3 ``SAC``'s).

    A class whose ``__init__`` takes ``**kwargs`` passes them on to the next ``__init__`` of its
    MRO; the chain ends at the first one without ``**kwargs``. ``self``, ``*args`` and
    ``**kwargs`` are left out.

    :param cls: the class.
    """
    named = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    names: list[str] = []
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        parameters = inspect.signature(klass.__init__).parameters.values()
        names += [p.name for p in parameters if p.kind in named and p.name != "self" and p.name not in names]
        if not any(p.kind is p.VAR_KEYWORD for p in parameters):
            break
    return names


def check_keywords(name: str, cls: type, kwargs: Mapping[str, Any]) -> None:
    """Raise a ``TypeError`` naming the class and the closest argument for an unknown keyword.

    :param name: the class's name, for the message.
    :param cls: the class whose ``__init__`` passes ``kwargs`` on to its base class's
        (TeamPbrlSAC: to FastSAC's, and on to SB3 ``SAC``'s); its own arguments are known ones
        too, for the hint.
    :param kwargs: the keywords passed on to the base class.
    """
    base = constructor_arguments(cls.__mro__[1])
    for key in kwargs:
        if key not in base:
            close = difflib.get_close_matches(key, constructor_arguments(cls), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise TypeError(f"{name}() got an unexpected keyword argument {key!r}{hint}")


def check_human_model_kwargs(human_model_kwargs: Any) -> None:
    """Raise a ``TypeError`` naming an argument :class:`HumanModel` does not take.

    :param human_model_kwargs: ``None`` or a dict of :class:`HumanModel` arguments.
    """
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


@dataclass
class ModelParts:
    """What :func:`build_parts` resolves and builds, for ``TeamPbrlSAC.__init__`` to store.

    :param env: the env to train on (``None`` when none was given, as ``load`` builds).
    :param owns_env: whether :func:`build_parts` built ``env`` (so closes it if the model fails).
    :param team_env_id: the registered id the env can be rebuilt from, else ``None``.
    :param human_policies: the human policy or policies of that id.
    :param access_budget: the access budget of that id.
    :param human_after_budget: who acts for the human once the budget is spent.
    :param human_action_space: the human's action box (the human model's output range).
    :param human_model_kwargs: :class:`HumanModel` arguments (``human_after_budget="bc"``).
    :param action_split: the env's action split (``None`` without an env).
    :param config: the preference-learning settings, resolved and checked.
    :param query_sampler: the query sampler.
    :param teacher: the teacher.
    """

    env: gym.Env | VecEnv | None
    owns_env: bool
    team_env_id: str | None
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None
    access_budget: float | None
    human_after_budget: str
    human_action_space: gym.spaces.Box | None
    human_model_kwargs: dict[str, Any]
    action_split: ActionSplit | None
    config: PbrlConfig
    query_sampler: QuerySampler
    teacher: Teacher

    def model_attributes(self) -> dict[str, Any]:
        """The model's attributes of the same names: every part but ``env`` and ``owns_env``."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("env", "owns_env")}


def build_parts(
    env: str | gym.Env | VecEnv | None,
    settings: Mapping[str, Any],
    *,
    human_policies: HumanPolicySpec | Sequence[HumanPolicySpec] | None = None,
    access_budget: float | None = None,
    human_after_budget: str | None = None,
    human_model_kwargs: dict[str, Any] | None = None,
    query_sampler: str | QuerySampler = "disagreement",
    teacher: str | Teacher | Callable[[SegmentPairs], np.ndarray] = "oracle",
    teacher_kwargs: dict[str, Any] | None = None,
    preferences_path: str | None = None,
    learning_starts: int = 1000,
    replay_buffer_class: type[TeamReplayBuffer] | None = None,
    seed: int | None = None,
) -> ModelParts:
    """Check TeamPbrlSAC's arguments, then resolve and build what they describe.

    Every argument is TeamPbrlSAC's of the same name (see its docstring).

    :param env: a team env id, a team env (possibly wrapped), any other Gymnasium env (a
        single-agent team) or a VecEnv of team envs.
    :param settings: the :class:`PbrlConfig` arguments (:data:`~sb3_teampref.algorithms.pbrl_config.ARGUMENTS`).
    :param seed: the run's seed (the teacher's).
    :return: the parts; an env built here is closed again if a later check fails.
    """
    if access_budget is not None:
        check_access_budget(access_budget)
    if human_after_budget is not None:
        check_human_after_budget(human_after_budget, 1.0 if access_budget is None else access_budget)
    check_human_model_kwargs(human_model_kwargs)
    if not (env is None or isinstance(env, (str, gym.Env, VecEnv))):
        raise TypeError(f"env must be a team env id, a TeamEnv (possibly wrapped) or a VecEnv of them, got {env!r}")
    team_env_id = resolve_env_id(env) if isinstance(env, str) else None
    builds_env = team_env_id is not None
    if builds_env and team_env_id not in DOMAINS:  # a single-agent team: no human settings
        check_no_human_settings(human_policies, access_budget, human_after_budget, where=team_env_id)
        if human_model_kwargs:
            raise ValueError(f"human_model_kwargs={human_model_kwargs} need a human, but {team_env_id} is a single-agent team")
    if isinstance(env, gym.Env) and isinstance(env.action_space, gym.spaces.Box) and env_attr(env, "action_split", None) is None:
        env = TeamEnv(env)  # an env that is no team env: a single-agent team
    if env is not None and not isinstance(env, str) and (human_policies, access_budget, human_after_budget) != (None,) * 3:
        raise ValueError(
            "human_policies, access_budget and human_after_budget are TeamPbrlSAC arguments only when env is an id; "
            "for an env instance, pass them to TeamEnv / gym.make instead"
        )
    if env is not None and not builds_env and (spec := domain_spec(env)) is not None:
        # An instance of a registered domain (gym.make, rl_zoo3): keep its id and human
        # settings, so that load() and evaluate_team() can rebuild it.
        team_env_id = spec.id
        human_policies, access_budget = spec.kwargs.get("human_policies"), spec.kwargs.get("access_budget")
    if team_env_id in DOMAINS:
        domain_human_policies(team_env_id, human_policies)  # e.g. "flexible" on a one-oracle domain
    family = env_family(team_env_id) if team_env_id is not None else "mujoco"
    config = PbrlConfig.from_arguments(settings, family)
    check_positive_int("learning_starts", learning_starts, allow_zero=True)
    if replay_buffer_class is not None and not issubclass(replay_buffer_class, TeamReplayBuffer):
        raise TypeError(f"replay_buffer_class must subclass TeamReplayBuffer, got {replay_buffer_class.__name__}")
    sampler = make_query_sampler(query_sampler)
    if isinstance(teacher, str) and teacher in TEACHERS:  # a scripted preset: the family's defaults first
        teacher_kwargs = {**TEACHER_DEFAULTS[family], **(teacher_kwargs or {})}
    teacher_obj = make_teacher(teacher, seed=seed, **(teacher_kwargs or {}))
    human_after_budget = human_after_budget or "random"
    if builds_env and human_model_kwargs and human_after_budget != "bc":
        raise ValueError(f"human_model_kwargs={human_model_kwargs} apply only with human_after_budget='bc'")
    if preferences_path is not None and (Path(preferences_path).is_dir() or not Path(preferences_path).parent.is_dir()):
        raise ValueError(
            f"preferences_path={str(preferences_path)!r} must be a file in an existing folder (the labels are written there)"
        )
    if builds_env:
        env = make_team_env(team_env_id, human_policies, access_budget, human_after_budget)
    try:
        action_split = team_action_split(env, config.stored_segment_length) if env is not None else None
        human_action_space = None
        if env is not None:
            human_after_budget = env_attr(env, "human_after_budget", "random")
            human_action_space = env_attr(env, "human_action_space", None)
            if human_model_kwargs and human_after_budget != "bc":
                raise ValueError(
                    f"human_model_kwargs={human_model_kwargs} apply only with human_after_budget='bc', "
                    f"but the env has human_after_budget={human_after_budget!r}"
                )
        if env is not None:
            config = config.for_env(ends_on_fall(env))
    except Exception:
        if builds_env:
            env.close()
        raise
    return ModelParts(
        env=env,
        owns_env=builds_env,
        team_env_id=team_env_id,
        human_policies=human_policies,
        access_budget=access_budget,
        human_after_budget=human_after_budget,
        human_action_space=human_action_space,
        human_model_kwargs=dict(human_model_kwargs or {}),
        action_split=action_split,
        config=config,
        query_sampler=sampler,
        teacher=teacher_obj,
    )
