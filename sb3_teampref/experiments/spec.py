"""Experiment grids: what a study runs, read from an RL-Zoo-style YAML spec and checked whole.

A spec (``zoo_configs/experiments/*.yml``) names the grid's axes and its scale::

    envs: [MAHighwayRight-v0, MAHalfCheetah-v0]
    conditions: [specified, flexible, no_access, partial_access]
    methods: [pebble, rune, surf]
    seeds: [0, 1, 2]
    n_timesteps: {MAHalfCheetah-v0: 1000000, MAHighwayRight-v0: 100000}   # or one number
    eval_freq: 10000
    eval_episodes: 10
    profile: paper           # cpu, paper, or a hyperparameter file
    params: {max_labels: 500}  # overrides the profile's entries, as -params does
    references: [sac]        # SB3 SAC on the true team reward, default human, full access
                             # (fastsac: the package's FastSAC, the same way)
    fork: true               # partial-access cells fork from `specified` at the budget step
                             # (the default; :mod:`sb3_teampref.experiments.fork`)
    claims: my_claims.yml    # the claims the report measures (a file beside the spec);
                             # default the paper's (claims.yml, package data)

A *cell* is one training: one env x condition x method x seed (:class:`Cell`). The paper's
experimental conditions have names (:data:`CONDITIONS`); a condition may also be a mapping of
env kwargs, with an optional ``name``. :func:`load_spec` checks everything before anything
starts: an unknown key, env id, condition or method stops it with a message naming the value
and the closest valid one. The rules are their owners': a method is checked by
:func:`~sb3_teampref.algorithms.pbrl_config.check_method`, a condition's env kwargs by
:func:`~sb3_teampref.envs.conditions.check_condition_kwargs` (TeamEnv's checks), the
hyperparameters (the profile's entry with ``params`` on top) by the zoo's
:func:`~sb3_teampref.zoo.config.check_entry`, which reads PbrlConfig's, and a ``claims`` file by
:func:`~sb3_teampref.experiments.claim_set.load_claims`.

An env may also be any other Gymnasium id with a ``Box`` action space (``HalfCheetah-v5``): a
single-agent team, with no human (:func:`~sb3_teampref.envs.registry.make_env`). Its only
condition is ``specified`` (no human settings); one that needs a human (``flexible``,
``no_access``, ``partial_access``, ``partial_access_bc``, an access budget below 1) stops the spec.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sb3_teampref.algorithms.pbrl_config import check_method
from sb3_teampref.common.validation import choices_hint, did_you_mean, shipped_names, shipped_yaml
from sb3_teampref.envs.conditions import CONDITION_KWARGS, CONDITIONS, check_condition_kwargs
from sb3_teampref.envs.registry import DOMAINS, domain_human_policies, env_family, is_single_agent_id
from sb3_teampref.envs.team_env import check_no_human_settings
from sb3_teampref.experiments.claim_set import ClaimsFileError, load_claims
from sb3_teampref.zoo.config import PROFILES, ZooConfigError, check_entry, validate_zoo_config, zoo_config_path

__all__ = [
    "CONDITIONS",
    "REFERENCES",
    "Cell",
    "ExperimentSpec",
    "ExperimentSpecError",
    "condition_env_kwargs",
    "load_spec",
    "shipped_specs",
    "spec_path",
]

#: Reference learners a spec may add (``references: [sac]``), on the true team reward with the
#: default human and full access; one cell per env and seed: ``sac`` is SB3's SAC, ``fastsac``
#: the package's :class:`~sb3_teampref.algorithms.fast_sac.FastSAC` (the same update, faster;
#: a spec with both measures that they learn alike). A spec of references only may leave
#: ``conditions`` and ``methods`` empty.
REFERENCES = ("sac", "fastsac")

_SPEC_KEYS = {
    "description": str,
    "envs": list,
    "conditions": list,
    "methods": list,
    "seeds": list,
    "n_timesteps": (int, float, dict),
    "eval_freq": int,
    "eval_episodes": int,
    "profile": str,
    "params": dict,
    "references": list,
    "fork": bool,
    "claims": str,
}
_REQUIRED = ("envs", "conditions", "methods", "seeds", "n_timesteps")


class ExperimentSpecError(ValueError):
    """A spec that cannot run; the message names the bad value."""


def spec_path(spec: str | Path) -> Path:
    """The path of a spec: a ``.yml`` path, or the name of a shipped one (``"figure4"``)."""
    return shipped_yaml(spec, _shipped_dir(), "experiment spec", ExperimentSpecError)


def _shipped_dir() -> Path:
    return zoo_config_path("cpu").parent / "experiments"


def shipped_specs() -> list[str]:
    """Names of the specs shipped in ``zoo_configs/experiments/``."""
    return shipped_names(_shipped_dir())


@dataclass(frozen=True)
class Cell:
    """One training of a grid: ``method`` is a PbRL method or a reference (``"sac"``)."""

    env_id: str
    condition: str
    method: str
    seed: int

    @property
    def key(self) -> str:
        """The cell's folder under the output directory, ``env/condition/method/seed_k``."""
        return f"{self.env_id}/{self.condition}/{self.method}/seed_{self.seed}"

    @property
    def is_reference(self) -> bool:
        return self.method in REFERENCES


def condition_env_kwargs(condition: str | Mapping[str, Any], env_id: str) -> dict[str, Any]:
    """The env kwargs of a condition on one env (the human policies and the access budget)."""
    if isinstance(condition, Mapping):
        return {k: v for k, v in condition.items() if k != "name"}
    return dict(CONDITIONS[condition][env_family(env_id)])


def _condition_name(condition: str | Mapping[str, Any]) -> str:
    if isinstance(condition, str):
        return condition
    if "name" in condition:
        return str(condition["name"])
    return ",".join(f"{k}={v}" for k, v in sorted(condition.items()))


@dataclass
class ExperimentSpec:
    """A checked experiment grid; build it with :func:`load_spec`.

    :param name: the spec's name (its file stem).
    :param envs: registered team env ids, or other Gymnasium ids (single-agent teams).
    :param conditions: condition name -> condition (a name of :data:`CONDITIONS` or env kwargs).
    :param methods: PbRL methods (:data:`~sb3_teampref.algorithms.team_pbrl_sac.METHODS`).
    :param seeds: seeds, one cell each.
    :param n_timesteps: env id -> steps per cell.
    :param eval_freq: env steps between evaluations of the true team return.
    :param eval_episodes: episodes per evaluation.
    :param profile: ``"cpu"``, ``"paper"`` or a hyperparameter file's path.
    :param params: hyperparameters overriding the profile's entries.
    :param references: reference learners (:data:`REFERENCES`).
    :param fork: partial-access cells start from the ``specified`` cell's exact state at their
        budget step instead of training the shared prefix again
        (:mod:`sb3_teampref.experiments.fork`); ``False``: every cell trains from step 0.
    :param claims: the claims file the report measures (an absolute path, checked by
        :func:`~sb3_teampref.experiments.claim_set.load_claims`); ``None``: the paper's
        (:data:`~sb3_teampref.experiments.claim_set.CLAIMS_FILE`).
    """

    name: str
    envs: list[str]
    conditions: dict[str, str | dict[str, Any]]
    methods: list[str]
    seeds: list[int]
    n_timesteps: dict[str, int]
    eval_freq: int = 10_000
    eval_episodes: int = 5
    profile: str = "cpu"
    params: dict[str, Any] = field(default_factory=dict)
    references: list[str] = field(default_factory=list)
    description: str = ""
    fork: bool = True
    claims: str | None = None

    def cells(self) -> list[Cell]:
        """Every cell, in the order they start: per env and seed, the methods then the references."""
        cells = []
        for env_id in self.envs:
            for seed in self.seeds:
                for condition in self.conditions:
                    cells += [Cell(env_id, condition, method, seed) for method in self.methods]
                cells += [Cell(env_id, "specified", ref, seed) for ref in self.references]
        return cells

    def env_kwargs(self, cell: Cell) -> dict[str, Any]:
        """The human side of a cell: its condition's env kwargs (references: the default human)."""
        if cell.is_reference:
            return {"access_budget": 1.0}
        return condition_env_kwargs(self.conditions[cell.condition], cell.env_id)

    def profile_entries(self) -> dict[str, Any]:
        """The profile's hyperparameter entries (a loaded, validated zoo file)."""
        return validate_zoo_config(self.profile if self.profile in PROFILES else Path(self.profile))

    def to_dict(self) -> dict[str, Any]:
        """The spec as the runner records it (``spec.json``); ``claims`` only where the spec names a
        file, so the record of a spec without one stays as it was."""
        recorded = {
            "name": self.name,
            "envs": self.envs,
            "conditions": self.conditions,
            "methods": self.methods,
            "seeds": self.seeds,
            "n_timesteps": self.n_timesteps,
            "eval_freq": self.eval_freq,
            "eval_episodes": self.eval_episodes,
            "profile": self.profile,
            "params": self.params,
            "references": self.references,
            "fork": self.fork,
        }
        if self.claims is not None:
            recorded["claims"] = self.claims
        return recorded


def _check_type(key: str, value: Any, where: str) -> None:
    allowed = _SPEC_KEYS[key]
    allowed = allowed if isinstance(allowed, tuple) else (allowed,)
    if allowed == (bool,):
        if not isinstance(value, bool):
            raise ExperimentSpecError(f"{where}: {key}={value!r} must be true or false")
        return
    if not isinstance(value, allowed) or isinstance(value, bool):
        names = " or ".join(t.__name__ for t in allowed)
        raise ExperimentSpecError(f"{where}: {key}={value!r} must be {names}")


def _check_env_id(env_id: Any, where: str) -> str:
    if env_id not in DOMAINS and not (isinstance(env_id, str) and is_single_agent_id(env_id)):
        raise ExperimentSpecError(f"{where}: unknown env id {env_id!r}{choices_hint(env_id, DOMAINS)}")
    return env_id


def _check_condition(condition: Any, env_ids: Sequence[str], where: str) -> None:
    if isinstance(condition, str):
        if condition not in CONDITIONS:
            raise ExperimentSpecError(f"{where}: unknown condition {condition!r}{choices_hint(condition, CONDITIONS)}")
    elif isinstance(condition, Mapping):
        try:
            check_condition_kwargs(condition, extra=("name",))
        except ValueError as error:
            raise ExperimentSpecError(f"{where}: condition {dict(condition)}: {error}") from None
    else:
        raise ExperimentSpecError(
            f"{where}: a condition is a name {sorted(CONDITIONS)} or a mapping of env kwargs, got {condition!r}"
        )
    for env_id in env_ids:  # e.g. "flexible" on a domain that ships one oracle
        kwargs = condition_env_kwargs(condition, env_id)
        try:
            if env_id not in DOMAINS:  # a single-agent team: no human settings
                check_no_human_settings(**{k: kwargs[k] for k in CONDITION_KWARGS if k in kwargs}, where=env_id)
                continue
            domain_human_policies(env_id, kwargs.get("human_policies"))
        except ValueError as error:
            raise ExperimentSpecError(f"{where}: condition {_condition_name(condition)!r}: {error}") from None


def _claims_file(claims: str, spec: str | Path | Mapping[str, Any], where: str) -> str:
    """The absolute path of a spec's ``claims`` file, read and checked whole
    (:func:`~sb3_teampref.experiments.claim_set.load_claims`).

    :param claims: the spec's value: a path, relative to the spec's folder (to the working
        directory for a loaded mapping).
    :param spec: what :func:`load_spec` was given.
    :param where: what the error messages name (the spec).
    :raises ExperimentSpecError: naming ``claims`` when no file is there (with the closest YAML
        file in that folder) or when the file is no claims file.
    """
    path = Path(claims)
    if not path.is_absolute() and not isinstance(spec, Mapping):
        path = Path(where).parent / path
    if not path.is_file():
        folder = path.parent
        near = [p.name for p in folder.iterdir() if p.suffix in (".yml", ".yaml")] if folder.is_dir() else []
        raise ExperimentSpecError(f"{where}: claims {claims!r}: no claims file at {str(path)!r}{did_you_mean(path.name, near)}")
    try:
        load_claims(path)
    except ClaimsFileError as error:
        raise ExperimentSpecError(f"{where}: claims {claims!r}: {error}") from None
    return str(path.resolve())


def load_spec(spec: str | Path | Mapping[str, Any], name: str | None = None) -> ExperimentSpec:
    """Read and check a spec; nothing is built or trained.

    :param spec: a path, a shipped spec's name (``"figure4"``), or the loaded mapping.
    :param name: the spec's name (default: the file stem, or ``"experiment"``).
    :raises ExperimentSpecError: naming the first bad key or value.
    """
    if isinstance(spec, Mapping):
        data, where = dict(spec), name or "experiment"
    else:
        path = spec_path(spec)
        where, name = str(path), name or path.stem
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as error:
            raise ExperimentSpecError(f"{where}: not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ExperimentSpecError(f"{where}: a spec is a mapping with the keys {sorted(_SPEC_KEYS)}")
    for key, value in data.items():
        if key not in _SPEC_KEYS:
            raise ExperimentSpecError(f"{where}: unknown key {key!r}{choices_hint(key, _SPEC_KEYS)}")
        _check_type(key, value, where)
    for key in _REQUIRED:
        if key not in data:
            raise ExperimentSpecError(f"{where}: missing key {key!r}")
        only_references = key in ("conditions", "methods") and data.get("references")
        if not data[key] and key != "n_timesteps" and not only_references:
            raise ExperimentSpecError(f"{where}: {key} is empty")
    envs = [_check_env_id(e, where) for e in data["envs"]]
    if len(set(envs)) != len(envs):
        raise ExperimentSpecError(f"{where}: envs lists an env twice: {envs}")
    conditions: dict[str, Any] = {}
    for condition in data["conditions"]:
        _check_condition(condition, envs, where)
        label = _condition_name(condition)
        if label in conditions:
            raise ExperimentSpecError(f"{where}: condition {label!r} is listed twice")
        conditions[label] = condition
    for method in data["methods"]:
        try:
            check_method(method)
        except ValueError as error:
            raise ExperimentSpecError(f"{where}: {error}") from None
    for ref in data.get("references", []):
        if ref not in REFERENCES:
            raise ExperimentSpecError(f"{where}: unknown reference {ref!r}{choices_hint(ref, REFERENCES)}")
    seeds = data["seeds"]
    if not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ExperimentSpecError(f"{where}: seeds must be distinct non-negative integers, got {seeds!r}")
    steps = data["n_timesteps"]
    if isinstance(steps, dict):
        for env_id in steps:
            _check_env_id(env_id, f"{where}: n_timesteps")
        missing = [e for e in envs if e not in steps]
        if missing:
            raise ExperimentSpecError(f"{where}: n_timesteps has no value for {missing}")
        steps = {e: steps[e] for e in envs}
    else:
        steps = dict.fromkeys(envs, steps)
    for env_id, value in steps.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0 or int(value) != value:
            raise ExperimentSpecError(f"{where}: n_timesteps for {env_id} must be a positive integer, got {value!r}")
    for key in ("eval_freq", "eval_episodes"):
        if key in data and data[key] <= 0:
            raise ExperimentSpecError(f"{where}: {key} must be a positive integer, got {data[key]!r}")
    profile = data.get("profile", "cpu")
    if profile not in PROFILES:
        candidate = Path(profile) if Path(profile).is_absolute() or isinstance(spec, Mapping) else Path(where).parent / profile
        if not candidate.is_file():
            raise ExperimentSpecError(f"{where}: profile {profile!r} is neither {sorted(PROFILES)} nor a file")
        profile = str(candidate.resolve())
    claims = _claims_file(data["claims"], spec, where) if "claims" in data else None
    result = ExperimentSpec(
        name=name or "experiment",
        envs=envs,
        conditions=conditions,
        methods=list(data["methods"]),
        seeds=list(seeds),
        n_timesteps={e: int(v) for e, v in steps.items()},
        eval_freq=int(data.get("eval_freq", 10_000)),
        eval_episodes=int(data.get("eval_episodes", 5)),
        profile=profile,
        params=dict(data.get("params") or {}),
        references=list(data.get("references", [])),
        description=str(data.get("description", "")),
        fork=bool(data.get("fork", True)),
        claims=claims,
    )
    try:
        entries = result.profile_entries()
    except ZooConfigError as error:
        raise ExperimentSpecError(f"{where}: profile: {error}") from None
    for env_id in envs:
        entry = entries.get(env_id, entries.get("default"))
        if entry is None:
            raise ExperimentSpecError(f"{where}: the profile {profile!r} has no entry for {env_id}")
        try:
            check_entry(env_id, {**entry, **result.params}, f"{where} params")
        except ZooConfigError as error:
            raise ExperimentSpecError(str(error)) from None
    return result
