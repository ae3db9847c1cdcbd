"""One run builder: a model from (env, condition, method, seed, profile, overrides).

Every entry point that starts a training builds its model here: the grid cells
(:mod:`sb3_teampref.experiments.cell`), the quickstart and the benchmarks call
:func:`build_run`; ``sb3-teampref train``, whose env, file and flags rl_zoo3 reads, takes the
same two pieces: :func:`method_layer` over its file's entry and :func:`make_model`. The
hyperparameters resolve in one order (:func:`run_hyperparams`):

    the profile's entry for the env (or its ``default`` entry) < the method's preset
    (:func:`~sb3_teampref.algorithms.pbrl_config.method_preset`: the method and, on MA Highway,
    its segment length) < ``overrides`` (a key given there wins over the preset, except
    ``method``: the method asked for is the run's)

A reference method (:data:`REFERENCE_LEARNERS`: SB3 SAC, the package's FastSAC) keeps only
its learner's arguments (SAC's; FastSAC's ``manual_backward`` too). The RL Zoo keys a run
applies itself (``n_timesteps``, ``env_kwargs``, ``policy``) leave the constructor arguments;
the other RL Zoo-only keys (``normalize``, wrappers, ...) are refused, since a run built here
trains outside rl_zoo3.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_teampref.algorithms.builders import constructor_arguments
from sb3_teampref.algorithms.pbrl_config import method_preset
from sb3_teampref.envs.registry import env_family, make_env
from sb3_teampref.zoo.config import PROFILES, ZooConfigError, validate_zoo_config

__all__ = [
    "REFERENCE_LEARNERS",
    "ZOO_KEYS_REFUSED",
    "ZOO_KEYS_USED",
    "build_run",
    "evaluate_zoo_strings",
    "make_model",
    "method_layer",
    "method_overrides",
    "profile_entry",
    "reference_class",
    "run_hyperparams",
]

#: The reference methods (no preferences: the true team reward) and the learner of each.
REFERENCE_LEARNERS: tuple[str, ...] = ("sac", "fastsac")
#: RL Zoo keys a run built here applies itself (the steps, the env's arguments, the policy).
ZOO_KEYS_USED = frozenset({"n_timesteps", "env_kwargs", "policy"})
#: RL Zoo-only keys a run built here refuses: it trains outside rl_zoo3.
ZOO_KEYS_REFUSED = frozenset(
    {"n_envs", "normalize", "frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs"}
)


def reference_class(method: str) -> type[BaseAlgorithm]:
    """The learner of a reference method.

    :param method: ``"sac"`` (SB3's SAC) or ``"fastsac"`` (the package's FastSAC).
    :raises ValueError: naming ``method`` when it is no reference method.
    """
    from stable_baselines3 import SAC

    from sb3_teampref.algorithms.fast_sac import FastSAC

    learners: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "fastsac": FastSAC}
    if method not in learners:
        raise ValueError(f"method {method!r} is no reference method; they are {list(REFERENCE_LEARNERS)}")
    return learners[method]


def _reference_arg_names(method: str) -> set[str]:
    """The hyperparameters a reference method's learner takes: SAC's, and FastSAC's own."""
    return set(constructor_arguments(reference_class(method))) - {"policy", "env", "_init_setup_model"}


def profile_entry(env_id: str, profile: str | Path | None = "cpu", overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A profile's entry for an env, with ``overrides`` on top (RL Zoo keys included).

    :param env_id: the env's id; an env the profile has no entry for takes its ``default`` entry.
    :param profile: a shipped profile (``"cpu"``, ``"paper"``), a zoo ``.yml`` file, or ``None``
        (no profile: the learner's own defaults).
    :param overrides: hyperparameters over the entry (a grid's ``params``).
    """
    entries = {} if profile is None else validate_zoo_config(profile if profile in PROFILES else Path(profile))
    return {**entries.get(env_id, entries.get("default", {})), **(overrides or {})}


def method_overrides(env_id: str, method: str) -> dict[str, Any]:
    """What choosing a PbRL ``method`` sets for ``env_id``: the method and, on MA Highway, its
    segment length (:func:`~sb3_teampref.algorithms.pbrl_config.method_preset`).

    :param env_id: the env, whose domain family picks the preset.
    :param method: a TeamPbrlSAC method (``"pebble"``, ``"surf"``, ``"rune"``).
    """
    return method_preset(method, env_family(env_id))


def method_layer(env_id: str, method: str | None, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What goes over a profile's entry for a run of ``method``: the method's preset
    (:func:`method_overrides`) where ``overrides`` do not set the key, then ``overrides``; the
    method asked for always wins.

    :param env_id: the env, whose domain family picks the preset.
    :param method: a TeamPbrlSAC method; ``None``: no preset (the method is the entry's or the
        overrides' own, as with the zoo's ``team_pbrl_sac`` key).
    :param overrides: hyperparameters over the entry (a grid's ``params``, the zoo's ``-params``).
    """
    overrides = dict(overrides or {})
    if method is None:
        return overrides
    preset = method_overrides(env_id, method)
    return {**overrides, **{k: v for k, v in preset.items() if k == "method" or k not in overrides}}


def run_hyperparams(
    env_id: str,
    method: str,
    profile: str | Path | None = "cpu",
    overrides: Mapping[str, Any] | None = None,
    n_timesteps: int | None = None,
    where: str | None = None,
) -> dict[str, Any]:
    """A run's constructor arguments, as JSON-able values (RL Zoo strings unevaluated).

    Profile entry < method preset < ``overrides`` (the method asked for always wins).

    :param env_id: the env's id.
    :param method: a TeamPbrlSAC method, or a reference method (:data:`REFERENCE_LEARNERS`:
        then only its learner's arguments are kept: SAC's, and FastSAC's ``manual_backward``).
    :param profile: as :func:`profile_entry`.
    :param overrides: as :func:`profile_entry`.
    :param n_timesteps: the run's steps, the default ``buffer_size`` (the buffer never wraps, as
        with SB3's 1M default, and a checkpoint holds no empty rows); ``None``: no default.
    :param where: what the error messages name (default: ``env_id``).
    :raises ZooConfigError: naming the RL Zoo-only keys the entry sets (:data:`ZOO_KEYS_REFUSED`).
    """
    overrides = dict(overrides or {})
    entry = profile_entry(env_id, profile, overrides)
    refused = sorted(set(entry) & ZOO_KEYS_REFUSED)
    if refused:
        raise ZooConfigError(f"{where or env_id}: {refused} are RL Zoo keys an experiment cell does not apply")
    hyperparams = {k: v for k, v in entry.items() if k not in ZOO_KEYS_USED}
    if n_timesteps is not None:
        hyperparams.setdefault("buffer_size", n_timesteps)
    if method in REFERENCE_LEARNERS:
        keep = _reference_arg_names(method)
        return {k: v for k, v in hyperparams.items() if k in keep}
    # The method's layer: the overrides (already in, so their order stays) and the preset.
    hyperparams.update({k: v for k, v in method_layer(env_id, method, overrides).items() if k not in ZOO_KEYS_USED})
    return hyperparams


def evaluate_zoo_strings(hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """RL Zoo's string forms as objects: ``policy_kwargs`` expressions, ``lin_<x>`` rates.

    :param hyperparams: constructor arguments as a zoo file writes them.
    """
    import torch.nn as nn

    out = dict(hyperparams)
    if isinstance(out.get("policy_kwargs"), str):
        out["policy_kwargs"] = eval(out["policy_kwargs"], {"dict": dict, "nn": nn})  # as rl_zoo3 does
    for key in ("learning_rate", "reward_learning_rate"):
        value = out.get(key)
        if isinstance(value, str) and value.startswith("lin_"):
            initial = float(value[4:])
            out[key] = lambda progress, initial=initial: progress * initial
    if isinstance(out.get("train_freq"), list):
        out["train_freq"] = tuple(out["train_freq"])
    return out


def build_run(
    env_id: str,
    condition: Mapping[str, Any] | None = None,
    method: str = "pebble",
    seed: int | None = 0,
    profile: str | Path | None = "cpu",
    overrides: Mapping[str, Any] | None = None,
    *,
    n_timesteps: int | None = None,
    hyperparams: Mapping[str, Any] | None = None,
    **model_kwargs: Any,
) -> BaseAlgorithm:
    """A new model for one run: TeamPbrlSAC, or a reference learner on the true team reward.

    :param env_id: the env's id (``"MAHalfCheetah-v0"``; for TeamPbrlSAC a short id such as
        ``"MAHalfCheetah"`` too when ``condition`` is ``None``).
    :param condition: the human side as env kwargs (a grid condition's, e.g.
        ``{"access_budget": 0.5}``): the env is built with them
        (:func:`~sb3_teampref.envs.registry.make_env`). ``None``: a reference learner gets the
        env with its defaults; TeamPbrlSAC gets the id and builds the env itself (human settings
        such as ``access_budget`` then go in ``overrides``).
    :param method: a TeamPbrlSAC method (``"pebble"``, ``"surf"``, ``"rune"``) or a reference
        method (:data:`REFERENCE_LEARNERS`).
    :param seed: the run's seed.
    :param profile: a shipped profile, a zoo ``.yml`` file, or ``None`` (the learner's defaults).
    :param overrides: hyperparameters over the profile's entry and the method's preset.
    :param n_timesteps: the run's steps (the default ``buffer_size``, see :func:`run_hyperparams`).
    :param hyperparams: the resolved constructor arguments, when the caller holds them already
        (a grid cell records them first); ``None``: :func:`run_hyperparams`.
    :param model_kwargs: further constructor arguments that are no hyperparameters
        (``verbose``, ``device``, ``preferences_path``, ...).
    """
    if hyperparams is None:
        hyperparams = run_hyperparams(env_id, method, profile, overrides, n_timesteps)
    kwargs = {**evaluate_zoo_strings(hyperparams), **model_kwargs}
    policy = profile_entry(env_id, profile, overrides).get("policy", "MlpPolicy")
    if method in REFERENCE_LEARNERS:
        return make_model(method, make_env(env_id, **(condition or {})), policy, seed, **kwargs)
    return make_model(method, env_id if condition is None else make_env(env_id, **condition), policy, seed, **kwargs)


def make_model(method: str, env: Any, /, policy: str | type = "MlpPolicy", seed: int | None = 0, **kwargs: Any) -> BaseAlgorithm:
    """The learner of ``method``, built on ``env`` with resolved constructor arguments.

    :param method: a reference method (:data:`REFERENCE_LEARNERS`: its learner) or a TeamPbrlSAC
        method (TeamPbrlSAC; the method itself is one of ``kwargs``, as :func:`run_hyperparams`
        resolves it: ``method`` and ``env`` are positional-only, so ``kwargs`` may hold ``method``).
    :param env: an env id, env or VecEnv (``sb3-teampref train``: rl_zoo3's VecEnv).
    :param policy: the SAC policy.
    :param seed: the run's seed.
    :param kwargs: the constructor arguments, as objects (:func:`evaluate_zoo_strings`).
    """
    if method in REFERENCE_LEARNERS:
        return reference_class(method)(policy, env, seed=seed, **kwargs)
    from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC

    return TeamPbrlSAC(env, policy, seed=seed, **kwargs)
