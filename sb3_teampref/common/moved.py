"""Names that moved to a higher layer, still importable from where users had them.

The command lines moved out of the library folders into :mod:`sb3_teampref.cli` (issue 38), so
``sb3_teampref.humans.diversity.flexibility_report`` now lives in
:mod:`sb3_teampref.cli.diversity`. A library module cannot import the CLI layer
(``setup.cfg``'s ``[importlinter]`` layers contract), so it keeps the old names with a
module-level ``__getattr__`` (PEP 562) that imports the new module by name when a name is first
read: the old import path gives the very same object, and nothing is imported until then::

    __getattr__, __dir__ = moved_names(__name__, {"main": "sb3_teampref.cli.diversity"})
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["moved_names"]


def moved_names(module: str, moved: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A module's ``__getattr__`` and ``__dir__`` for names that moved to other modules.

    :param module: the module that keeps the old names (its ``__name__``).
    :param moved: each old name -> the module it lives in now (it keeps its name there).
    :return: ``(__getattr__, __dir__)``, to assign at the module's top level.
    """
    moved = dict(moved)

    def __getattr__(name: str) -> Any:
        if name not in moved:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(moved[name]), name)
        setattr(sys.modules[module], name, value)  # read once: later reads skip this hook
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[module]), *moved})

    return __getattr__, __dir__
