"""Checks that name the bad value, before any work: close-match hints and shipped files by name.

Every checker of user input (the zoo's hyperparameter files, the grid specs, the study
protocols, :class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig`) words an unknown name the
same way, through these helpers: ``unknown method 'pebbel'; did you mean 'pebble'? (choose one
of ['pebble', 'rune', 'surf'])``. A shipped YAML file (a grid spec, a study protocol) is found
by name, or refused with the closest shipped one, by :func:`shipped_yaml`.

This module sits in the bottom layer (``setup.cfg``'s ``[importlinter]`` contract): it imports
no other folder of ``sb3_teampref``; each caller raises its own error class.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = ["check_choice", "choices_hint", "did_you_mean", "shipped_data", "shipped_names", "shipped_yaml", "unknown"]

#: Where the shipped data (``zoo_configs/``) lies: beside the package in a source checkout, in
#: ``<prefix>/share/sb3_teampref`` for a wheel (its data files).
_DATA_ROOTS = (Path(__file__).resolve().parents[2], Path(sys.prefix) / "share" / "sb3_teampref")


def did_you_mean(value: Any, valid: Iterable[Any]) -> str:
    """``"; did you mean 'x'?"`` for the valid name closest to ``value``, else ``""``.

    :param value: the bad value (compared as text).
    :param valid: the names it could have been.
    """
    close = difflib.get_close_matches(str(value), [str(v) for v in valid], n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def choices_hint(value: Any, valid: Iterable[Any]) -> str:
    """:func:`did_you_mean` and then the valid names: ``"; did you mean 'x'? (choose one of [...])"``.

    :param value: the bad value.
    :param valid: the names it could have been (listed sorted).
    """
    valid = list(valid)
    return f"{did_you_mean(value, valid)} (choose one of {sorted(valid, key=str)})"


def unknown(what: str, value: Any, valid: Iterable[Any]) -> str:
    """The message for a ``value`` that is none of ``valid``: ``"unknown {what} {value!r}..."``.

    :param what: what the value names, e.g. ``"method"`` or ``"key"``.
    :param value: the bad value.
    :param valid: the valid names.
    """
    return f"unknown {what} {value!r}{choices_hint(value, valid)}"


def check_choice(what: str, value: Any, valid: Iterable[Any], error: type[Exception] = ValueError) -> Any:
    """Return ``value`` if it is one of ``valid``; else raise ``error`` with :func:`unknown`'s message.

    :param what: what the value names, e.g. ``"method"``.
    :param value: the value to check.
    :param valid: the valid names.
    :param error: the exception class to raise.
    """
    valid = list(valid)
    if value not in valid:
        raise error(unknown(what, value, valid))
    return value


def shipped_data(relative: str) -> Path | None:
    """The shipped file or folder ``zoo_configs/<relative>``, or ``None`` if this install has none.

    :param relative: a path inside ``zoo_configs/``, e.g. ``"team_pbrl_sac.yml"`` or ``"studies"``.
    """
    for root in _DATA_ROOTS:
        if (root / "zoo_configs" / relative).exists():
            return root / "zoo_configs" / relative
    return None


def shipped_names(folder: Path) -> list[str]:
    """The names (file stems) of the ``.yml`` files shipped in ``folder``, sorted."""
    return sorted(p.stem for p in folder.glob("*.yml"))


def shipped_yaml(name: str | Path, folder: Path, what: str, error: type[Exception] = ValueError) -> Path:
    """A YAML file by path (``*.yml``, ``*.yaml``) or by the name of one shipped in ``folder``.

    :param name: a path, or a shipped file's stem (``"figure4"``).
    :param folder: where the shipped ones are.
    :param what: what the file holds, for messages (``"experiment spec"``).
    :param error: the exception class to raise.
    :raises error: when there is no such file, naming it (and the closest shipped name).
    """
    path = Path(name)
    if path.suffix in (".yml", ".yaml"):
        if not path.is_file():
            raise error(f"no {what} at {str(path)!r}")
        return path
    candidate = folder / f"{name}.yml"
    if not candidate.is_file():
        shipped = shipped_names(folder)
        hint = did_you_mean(name, shipped) or f"; valid: {shipped}"
        raise error(f"no shipped {what} {str(name)!r}{hint}")
    return candidate
