"""The paper's claims as data: a claims file (``claims.yml``'s layout), read and checked whole.

The claims (their text, the conditions, methods and envs each compares, its thresholds) are data:
``claims.yml`` beside this module (:data:`CLAIMS_FILE`, package data), or a file of one's own
that a grid spec names (its ``claims:`` key, :func:`~sb3_teampref.experiments.spec.load_spec`).
:func:`load_claims` reads and checks one whole: an unknown key or name stops it with a
:class:`ClaimsFileError` naming it and the closest valid one. Nothing here measures a claim
(:mod:`~sb3_teampref.experiments.claims` does), so a spec can check its claims file before any
cell starts.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sb3_teampref.algorithms.pbrl_config import METHODS
from sb3_teampref.envs.conditions import CONDITIONS
from sb3_teampref.envs.registry import DOMAINS

__all__ = ["CLAIMS_FILE", "ClaimDefinition", "ClaimSet", "ClaimsFileError", "Comparison", "load_claims"]

#: The paper's claims, as data (package data).
CLAIMS_FILE = Path(__file__).with_name("claims.yml")


class ClaimsFileError(ValueError):
    """A claims file that cannot be read: the message names the file, the claim and the key."""


#: The comparison kinds: the key that names each, and the other keys each may have.
_KINDS = {
    "conditions": ("pooled", "requires"),
    "drop": ("requires",),
    "at_least": ("condition", "requires"),
    "methods": ("condition", "pooled", "requires"),
}
#: The comparisons made per method of the grid (the others, ``methods``, name their methods).
_PER_METHOD = ("conditions", "drop", "at_least")
_CLAIM_KEYS = ("number", "text", "compare", "requires", "envs", "scoped", "note")
_FILE_KEYS = ("paper_methods", "claims")
_REQUIRES_KEYS = ("conditions", "methods")


@dataclass(frozen=True)
class Comparison:
    """One comparison of a claim, as ``claims.yml`` writes it; claimed above 0.

    ``kind`` is ``"conditions"`` (``groups``: ``(a, b)``, condition ``a`` minus condition ``b``
    per method and env), ``"drop"`` (``groups``: ``(c,)``, within each cell of condition ``c``
    the reading at the access budget step minus the next), ``"at_least"`` (the normalised score
    of ``condition`` at least ``threshold``, per method and env) or ``"methods"`` (``groups``:
    ``(a, b)``, method ``a`` minus method ``b`` under ``condition``, per env). ``pooled``: also
    rliable's pooled IQM over the envs. ``requires``: the conditions and methods the grid needs
    for it to be measured.
    """

    kind: str
    groups: tuple[str, ...] = ()
    condition: str | None = None
    threshold: float | None = None
    pooled: bool = False
    requires: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def per_method(self) -> bool:
        """Whether it is made per method of the grid (all kinds but ``methods``)."""
        return self.kind in _PER_METHOD


@dataclass(frozen=True)
class ClaimDefinition:
    """One claim of the paper, as ``claims.yml`` writes it: what it says and what it compares.

    ``envs``: only these envs, in this order (empty: the grid's). ``scoped``: the claim is about
    every paper method (:attr:`ClaimSet.paper_methods`). ``requires``: the conditions and methods
    the grid needs for the claim to be measured.
    """

    number: int
    text: str
    comparisons: tuple[Comparison, ...]
    requires: dict[str, tuple[str, ...]] = field(default_factory=dict)
    envs: tuple[str, ...] = ()
    scoped: bool = True
    note: str = ""


@dataclass(frozen=True)
class ClaimSet:
    """The claims of a claims file (:func:`load_claims`), in its order, and the paper's methods."""

    paper_methods: tuple[str, ...]
    claims: tuple[ClaimDefinition, ...]
    source: Path | None = None


def _hint(value: Any, valid: Iterable[Any]) -> str:
    """``"; did you mean 'x'? (choose one of [...])"``: the closest valid name, then them all."""
    valid = sorted(str(v) for v in valid)
    close = difflib.get_close_matches(str(value), valid, n=1)
    return (f"; did you mean {close[0]!r}?" if close else "") + f" (choose one of {valid})"


def _fail(where: str, message: str) -> ClaimsFileError:
    """The error for ``where`` in a claims file (the file, the claim, the comparison)."""
    return ClaimsFileError(f"{where}: {message}")


def _check_keys(data: Any, allowed: Sequence[str], where: str, required: Sequence[str] = ()) -> Mapping[str, Any]:
    """``data`` as a mapping with only ``allowed`` keys and every ``required`` one."""
    if not isinstance(data, Mapping):
        raise _fail(where, f"must be a mapping with the keys {list(allowed)}, got {data!r}")
    for key in data:
        if key not in allowed:
            raise _fail(where, f"unknown key {key!r}{_hint(key, allowed)}")
    for key in required:
        if key not in data:
            raise _fail(where, f"missing key {key!r}")
    return data


def _names(
    value: Any, valid: Mapping[str, Any] | Sequence[str], what: str, where: str, length: int | None = None
) -> tuple[str, ...]:
    """A list of ``what`` names, each one of ``valid`` (and ``length`` of them, where given)."""
    if not isinstance(value, list) or (length is not None and len(value) != length):
        size = f"{length} " if length is not None else ""
        raise _fail(where, f"{what}s must be a list of {size}names, got {value!r}")
    for name in value:
        if name not in valid:
            raise _fail(where, f"unknown {what} {name!r}{_hint(name, valid)}")
    return tuple(value)


def _name(value: Any, valid: Mapping[str, Any], what: str, where: str) -> str:
    if value not in valid:
        raise _fail(where, f"unknown {what} {value!r}{_hint(value, valid)}")
    return value


def _flag(value: Any, key: str, where: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(where, f"{key}={value!r} must be true or false")
    return value


def _requires(data: Any, where: str) -> dict[str, tuple[str, ...]]:
    """A ``requires`` mapping, checked: ``{"conditions": (...), "methods": (...)}``."""
    where = f"{where}, requires"
    data = _check_keys(data, _REQUIRES_KEYS, where)
    valid = {"conditions": CONDITIONS, "methods": METHODS}
    return {key: _names(data[key], valid[key], key[:-1], where) for key in _REQUIRES_KEYS if key in data}


def _comparison(data: Any, where: str) -> Comparison:
    """One entry of a claim's ``compare``, checked: its kind's key, then the keys that kind may have."""
    if not isinstance(data, Mapping):
        raise _fail(where, f"a comparison is a mapping with one of the keys {list(_KINDS)}, got {data!r}")
    kinds = [k for k in _KINDS if k in data]
    if len(kinds) != 1:
        others = [k for k in data if k not in {k for allowed in _KINDS.values() for k in allowed}]
        hint = f" (unknown key {others[0]!r}{_hint(others[0], _KINDS)})" if others and not kinds else ""
        raise _fail(where, f"a comparison has exactly one of the keys {list(_KINDS)}, got {sorted(data)}{hint}")
    kind = kinds[0]
    data = _check_keys(data, (kind, *_KINDS[kind]), where, required=("condition",) if "condition" in _KINDS[kind] else ())
    condition = _name(data["condition"], CONDITIONS, "condition", where) if "condition" in data else None
    threshold = None
    if kind == "conditions":
        groups = _names(data[kind], CONDITIONS, "condition", where, length=2)
    elif kind == "methods":
        groups = _names(data[kind], METHODS, "method", where, length=2)
    elif kind == "drop":
        groups = (_name(data[kind], CONDITIONS, "condition", where),)
    else:
        value = data[kind]
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise _fail(where, f"at_least={value!r} must be a number")
        groups, threshold = (), float(value)
    return Comparison(
        kind=kind,
        groups=groups,
        condition=condition,
        threshold=threshold,
        pooled=_flag(data.get("pooled", False), "pooled", where),
        requires=_requires(data.get("requires", {}), where),
    )


def _claim_definition(data: Any, path: Path, index: int) -> ClaimDefinition:
    """The ``index``-th claim of the file (from 1), checked; its errors name it by its number."""
    where = f"{path}: claim {index}"
    data = _check_keys(data, _CLAIM_KEYS, where, required=("number", "text", "compare"))
    number = data["number"]
    if not isinstance(number, int) or isinstance(number, bool):
        raise _fail(where, f"number={number!r} must be an integer")
    where = f"{path}: claim {number}"
    for key in ("text", "note"):
        if key in data and not isinstance(data[key], str):
            raise _fail(where, f"{key}={data[key]!r} must be text")
    compare = data["compare"]
    if not isinstance(compare, list) or not compare:
        raise _fail(where, f"compare must be a list of comparisons, got {compare!r}")
    return ClaimDefinition(
        number=number,
        text=data["text"],
        comparisons=tuple(_comparison(c, f"{where}, comparison {i + 1}") for i, c in enumerate(compare)),
        requires=_requires(data.get("requires", {}), where),
        envs=_names(data["envs"], DOMAINS, "env", where) if "envs" in data else (),
        scoped=_flag(data.get("scoped", True), "scoped", where),
        note=data.get("note", ""),
    )


def load_claims(path: str | Path | None = None) -> ClaimSet:
    """Read and check a claims file (``claims.yml``'s layout); nothing is measured.

    :param path: the YAML file; default :data:`CLAIMS_FILE`, the paper's claims.
    :return: its claims, in its order.
    :raises ClaimsFileError: where the file is not YAML, or a key, a condition, a method or an
        env id is unknown (naming it and the closest valid one), or a value has the wrong type.
    """
    path = Path(path) if path is not None else CLAIMS_FILE
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ClaimsFileError(f"{path}: not YAML: {error}") from None
    data = _check_keys(data, _FILE_KEYS, str(path), required=_FILE_KEYS)
    paper_methods = _names(data["paper_methods"], METHODS, "method", f"{path}, paper_methods")
    if not isinstance(data["claims"], list):
        raise _fail(str(path), f"claims must be a list, got {data['claims']!r}")
    claims = tuple(_claim_definition(c, path, i + 1) for i, c in enumerate(data["claims"]))
    numbers = [c.number for c in claims]
    if len(set(numbers)) != len(numbers):
        raise _fail(str(path), f"claim numbers must be unique, got {numbers}")
    return ClaimSet(paper_methods, claims, path)
