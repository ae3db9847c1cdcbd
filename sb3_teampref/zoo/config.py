"""RL-Zoo-style hyperparameter files for TeamPbrlSAC: where they are and what they may hold.

A file in ``zoo_configs/`` maps registered team env ids (and optionally ``default``) to one
entry each, in RL Baselines3 Zoo's format. Any other Gymnasium id (``Hopper-v5``) is a
single-agent team (no human): its entry, or ``default``, holds its base env's ``env_kwargs``
and no human settings. An entry's keys are

* the keys RL Zoo consumes itself (:data:`ZOO_KEYS`: ``n_timesteps``, ``env_kwargs``, ...),
* and :class:`~sb3_teampref.TeamPbrlSAC` constructor arguments: SB3 ``SAC``'s and the PbRL
  ones (feedback schedule, reward model, teacher, query sampler, method).

The human side of an experimental condition is the env's: Human Flexibility
(``human_policies``), the access budget (``access_budget``) and who stands in for the human
after it (``human_after_budget``: ``random`` or ``bc``) sit in the nested
``env_kwargs``; a teacher's parameters in the nested ``teacher_kwargs``.

:func:`validate_zoo_config` checks a whole file (unknown env ids, unknown keys, wrong types)
before anything is built, so a typo fails with a message naming it, not mid-training. It needs
only PyYAML: nothing here imports rl_zoo3. The rules on values are not listed here but read
from their owners: the preference-learning settings are checked by
:meth:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig.from_arguments` (what TeamPbrlSAC
refuses, with its message), the human side of ``env_kwargs`` by
:func:`~sb3_teampref.envs.conditions.check_human_side` (TeamEnv's checks).
"""

from __future__ import annotations

import functools
import inspect
import sys
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import yaml
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import VecEnv

from sb3_teampref.algorithms.fast_sac import check_manual_backward
from sb3_teampref.algorithms.pbrl_config import PBRL_DEFAULTS, PbrlConfig, check_positive_int
from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC
from sb3_teampref.common.validation import did_you_mean, shipped_data, unknown
from sb3_teampref.envs.conditions import check_human_side
from sb3_teampref.envs.registry import (
    DOMAINS,
    HUMAN_ENV_KWARGS,
    check_team_env_kwargs,
    domain_human_policies,
    is_single_agent_id,
)
from sb3_teampref.envs.team_env import check_no_human_settings
from sb3_teampref.feedback.query_samplers import QUERY_SAMPLERS
from sb3_teampref.feedback.teachers import TEACHER_NAMES
from sb3_teampref.humans.policies import check_human_policy_spec

__all__ = [
    "PROFILES",
    "ZOO_KEYS",
    "ZooConfigError",
    "check_entry",
    "check_env_kwargs",
    "check_settings",
    "validate_zoo_config",
    "zoo_config_path",
]

#: Profiles shipped in ``zoo_configs/``: ``-conf cpu`` / ``-conf paper`` picks one.
PROFILES: dict[str, str] = {"cpu": "team_pbrl_sac.yml", "paper": "team_pbrl_sac_paper.yml"}

#: Entry keys RL Zoo's ExperimentManager consumes itself, with the YAML types it accepts
#: (strings are Python expressions or class paths that RL Zoo evaluates).
ZOO_KEYS: dict[str, tuple[type, ...]] = {
    "n_timesteps": (int, float),
    "env_kwargs": (dict,),
    "n_envs": (int,),
    "normalize": (bool, str, dict),
    "frame_stack": (int,),
    "env_wrapper": (str, list, dict),
    "vec_env_wrapper": (str, list, dict),
    "callback": (str, list, dict),
    "monitor_kwargs": (dict, str),
    "noise_type": (str,),
    "noise_std": (int, float),
}
#: Constructor arguments that RL Zoo evaluates from a string (``"dict(net_arch=[256])"``,
#: ``"lin_3e-4"``, a class path) or a list (``train_freq: [1, "episode"]``).
_ZOO_STRING_FORMS: dict[str, tuple[type, ...]] = {
    "learning_rate": (str,),
    "policy_kwargs": (str,),
    "replay_buffer_kwargs": (str,),
    "replay_buffer_class": (str,),
    "policy": (str,),
    "train_freq": (list,),
}
#: Set by RL Zoo's own flags, so not allowed in a file.
_FLAG_KEYS = {
    "env": "--env",
    "seed": "--seed",
    "verbose": "--verbose",
    "device": "--device",
    "tensorboard_log": "--tensorboard-log",
}
_PRIVATE = {"_init_setup_model", "kwargs", "self"}
#: Arguments whose string value must be one of a fixed set of names (``method``: checked with
#: the rest of the config, by :meth:`PbrlConfig.from_arguments`).
_CHOICES: dict[str, Sequence[str]] = {
    "query_sampler": list(QUERY_SAMPLERS),
    "teacher": list(TEACHER_NAMES),
}


class ZooConfigError(ValueError):
    """A hyperparameter file or entry that TeamPbrlSAC cannot run; the message names the value."""


def zoo_config_path(name: str) -> Path:
    """The path of a shipped hyperparameter file.

    :param name: a profile (``"cpu"``, ``"paper"``) or a file name in ``zoo_configs/``.
    :raises ZooConfigError: when the file is not shipped with this install.
    """
    file = PROFILES.get(name, name)
    path = shipped_data(file)
    if path is not None and path.is_file():
        return path
    raise ZooConfigError(f"no shipped hyperparameter file {file!r} (profiles: {sorted(PROFILES)}); pass a path with -conf")


@functools.cache
def _constructor_hints() -> dict[str, Any]:
    """Type hints of every TeamPbrlSAC / SAC constructor argument a file may set."""
    hints: dict[str, Any] = {}
    for cls in (SAC, TeamPbrlSAC):
        module = sys.modules[cls.__module__]
        resolved = typing.get_type_hints(cls.__init__, vars(module), {"VecEnv": VecEnv})
        for name in inspect.signature(cls.__init__).parameters:
            if name not in _PRIVATE:
                hints[name] = resolved.get(name, Any)
    return hints


def _accepts(value: Any, hint: Any) -> bool:
    """Whether a YAML value (None, bool, int, float, str, list, dict) can stand for ``hint``."""
    if hint is Any:
        return True
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        return any(_accepts(value, arg) for arg in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin is type:
        return isinstance(value, str)  # a class path
    if origin is not None and isinstance(origin, type):
        if issubclass(origin, Mapping):
            return isinstance(value, dict)
        if issubclass(origin, Sequence):
            return isinstance(value, (list, tuple)) and all(_accepts(v, typing.get_args(hint)[0]) for v in value)
        if issubclass(origin, Callable):
            return False  # YAML holds no callables
        return isinstance(value, origin)
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True  # an annotation this checker does not model: leave it to the constructor


def _type_name(hint: Any) -> str:
    return str(hint).replace("typing.", "").replace("collections.abc.", "")


def check_entry(env_id: str, entry: Any, where: str = "") -> None:
    """Check one entry: known keys with the right YAML types, and the human settings.

    :param env_id: the entry's key (a team env id or ``"default"``).
    :param entry: the entry as loaded from YAML, possibly merged with ``-params``.
    :param where: the file, for messages.
    :raises ZooConfigError: naming the first bad key or value.
    """
    at = f"{where}: {env_id}" if where else env_id
    if not isinstance(entry, dict):
        raise ZooConfigError(f"{at}: an entry must be a mapping of hyperparameters, got {entry!r}")
    hints = _constructor_hints()
    for key, value in entry.items():
        if key in _FLAG_KEYS:
            raise ZooConfigError(f"{at}: {key!r} is set by rl_zoo3's {_FLAG_KEYS[key]} flag, not in the file")
        if key in ZOO_KEYS:
            allowed = ZOO_KEYS[key]
            if not isinstance(value, allowed) or (isinstance(value, bool) and bool not in allowed):
                expected = " or ".join(t.__name__ for t in allowed)
                raise ZooConfigError(f"{at}: {key}={value!r} must be {expected}")
            continue
        if key not in hints:
            raise ZooConfigError(f"{at}: unknown hyperparameter {key!r}{did_you_mean(key, [*hints, *ZOO_KEYS])}")
        if not (_accepts(value, hints[key]) or isinstance(value, _ZOO_STRING_FORMS.get(key, ()))):
            raise ZooConfigError(f"{at}: {key}={value!r} ({type(value).__name__}) must be {_type_name(hints[key])}")
        if key in _CHOICES and isinstance(value, str) and value not in _CHOICES[key]:
            raise ZooConfigError(f"{at}: {unknown(key, value, _CHOICES[key])}")
    check_settings(env_id, entry, at)
    check_env_kwargs(env_id, entry.get("env_kwargs") or {}, f"{at}: env_kwargs")


def check_settings(env_id: str, entry: dict[str, Any], where: str = "") -> None:
    """Check an entry's values as TeamPbrlSAC would: its config (:meth:`PbrlConfig.from_arguments`,
    the schedule's ranges, the label budget, the method), ``learning_starts`` and FastSAC's
    ``manual_backward`` (:func:`~sb3_teampref.algorithms.fast_sac.check_manual_backward`).

    The rules are PbrlConfig's, not listed again here: an entry is refused exactly when the
    model would refuse it, with the same message after ``where``.

    :param env_id: a team env id, whose domain family gives the defaults; ``"default"`` (an
        entry for any env): checked on every family.
    :param entry: the entry, with the YAML types already checked.
    :param where: the file and env id, for messages.
    :raises ZooConfigError: naming the first bad setting and its value.
    """
    families = [DOMAINS[env_id].family] if env_id in DOMAINS else list(PBRL_DEFAULTS)
    try:
        for family in families:
            PbrlConfig.from_arguments(entry, family)
        if "learning_starts" in entry:
            check_positive_int("learning_starts", entry["learning_starts"], allow_zero=True)
        if "manual_backward" in entry:
            check_manual_backward(entry["manual_backward"])
    except (TypeError, ValueError) as error:
        raise ZooConfigError(f"{where}: {error}" if where else str(error)) from None


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any], where: str = "--env-kwargs") -> None:
    """Check a team env's keyword arguments: known names, the access budget (and who acts after
    it), the human policies.

    :param env_id: a team env id (or ``"default"``: then only the values are checked). For a
        single-agent team (any other Gymnasium id) the kwargs are its base env's: every human
        setting is refused.
    :param env_kwargs: an entry's ``env_kwargs``, or ``--env-kwargs`` as parsed.
    :param where: where they come from, for messages.
    :raises ZooConfigError: naming the first bad key or value.
    """
    try:
        if is_single_agent_id(env_id):
            check_no_human_settings(**{k: env_kwargs[k] for k in HUMAN_ENV_KWARGS if k in env_kwargs}, where=env_id)
            human = [f"{k}={env_kwargs[k]!r}" for k in HUMAN_ENV_KWARGS if k in env_kwargs]
            if human:  # the defaults, which would reach the base env's constructor
                raise ValueError(f"{env_id} is a single-agent team (no human): leave out {', '.join(human)}")
            return
        if env_id in DOMAINS:
            check_team_env_kwargs(env_id, env_kwargs)
        check_human_side(env_kwargs)
        if env_id in DOMAINS and "human_policies" in env_kwargs:
            humans = domain_human_policies(env_id, env_kwargs["human_policies"])
            for spec in [humans] if isinstance(humans, (str, Path)) else humans:
                check_human_policy_spec(spec)
    except (TypeError, ValueError, FileNotFoundError) as error:
        raise ZooConfigError(f"{where}: {error}") from None


def validate_zoo_config(config: str | Path | dict[str, Any]) -> dict[str, Any]:
    """Load and check a whole hyperparameter file; return its entries.

    :param config: a path to a ``.yml`` file, a profile name (``"cpu"``, ``"paper"``), or the
        loaded mapping.
    :raises ZooConfigError: for an unknown env id, an unknown key or a wrong type, naming it.
    """
    where = ""
    if not isinstance(config, dict):
        path = Path(config) if Path(config).suffix in (".yml", ".yaml") else zoo_config_path(str(config))
        where = str(path)
        try:
            config = yaml.safe_load(path.read_text())
        except yaml.YAMLError as error:
            raise ZooConfigError(f"{where}: not valid YAML: {error}") from None
    if not isinstance(config, dict) or not config:
        raise ZooConfigError(f"{where or 'config'}: must map env ids to hyperparameter entries")
    for env_id, entry in config.items():
        if env_id != "default" and env_id not in DOMAINS and not is_single_agent_id(str(env_id)):
            hint = did_you_mean(env_id, DOMAINS) or f"; registered team envs: {sorted(DOMAINS)}"
            raise ZooConfigError(f"{where}: unknown env id {env_id!r}{hint}")
        check_entry(env_id, entry, where)
    return config
