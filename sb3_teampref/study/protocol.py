"""A study's protocol: a YAML file under ``zoo_configs/studies/``, checked before anything runs.

::

    title: Team cooperation study
    layout: study                 # a TeamKitchen layout name
    time_limit: 180               # seconds per treatment game
    max_steps: 200                # env steps per game
    order: counterbalanced        # or fixed: every participant plays the treatments as listed
    welcome: |                    # page 1: the information sheet; continuing is consent
      ...
    treatments:                   # Case 1, then Case 2 (the questionnaire's cases)
      - name: adaptive
        title: Adaptive case
        helper: adaptive          # rigid, adaptive or idle
        plan: null                # a person plan whose next action is highlighted (the rigid case)
        seed: 0                   # the game's reset seed
        instructions: ...
      - name: rigid
        ...
    practice: {helper: idle, time_limit: 120, seed: 0}
    demos:                        # page 3: joint policies that succeed, replayed from the env
      - {title: ..., person: rigid_plan, helper: rigid, seed: 0}
    questionnaire: paper          # the appendix's 16 items

:func:`load_protocol` reads a shipped protocol by name or a file by path and refuses any bad
value with a :class:`ProtocolError` that names it, before a server starts (the close-match
hints and the shipped-file lookup are :mod:`sb3_teampref.common.validation`'s, as the grid
specs').

:func:`write_protocol` writes a variant of one, some keys changed, for a trial run or a test.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from sb3_teampref.common.validation import choices_hint, did_you_mean, shipped_data, shipped_names, shipped_yaml
from sb3_teampref.envs.kitchen import HELPERS, PERSON_PLANS, KitchenLayout, get_layout
from sb3_teampref.study.questionnaire import Question, paper_questionnaire

if TYPE_CHECKING:
    from sb3_teampref.study.labelling_protocol import LabellingProtocol

__all__ = [
    "DEMO_PERSONS",
    "KINDS",
    "ORDERS",
    "Demo",
    "Practice",
    "ProtocolError",
    "StudyProtocol",
    "Treatment",
    "load_protocol",
    "protocol_path",
    "shipped_protocols",
    "write_protocol",
]

#: The protocol kinds (the key ``kind``): ``team``, the default, the team cooperation study;
#: ``labelling``, people label segment pairs while a team trains
#: (:mod:`~sb3_teampref.study.labelling_protocol`).
KINDS = ("team", "labelling")
#: ``counterbalanced``: the k-th enrolled participant plays the treatments as listed when k is
#: even, in reverse when odd; ``fixed``: everyone as listed.
ORDERS = ("counterbalanced", "fixed")
#: The scripted persons a demo can show (:mod:`sb3_teampref.envs.kitchen.persons`).
DEMO_PERSONS = ("rigid_plan", "solo_plan", "adapting", "own_strategy")
_NAME = re.compile(r"[a-z][a-z0-9_]{0,31}")
_KEYS = {
    "kind",
    "title",
    "layout",
    "time_limit",
    "max_steps",
    "order",
    "welcome",
    "treatments",
    "practice",
    "demos",
    "questionnaire",
}
_TREATMENT_KEYS = {"name", "title", "helper", "plan", "seed", "instructions"}
_PRACTICE_KEYS = {"helper", "time_limit", "seed"}
_DEMO_KEYS = {"kind", "title", "person", "helper", "seed"}


class ProtocolError(ValueError):
    """A bad study protocol: the message names the file, the key and the value."""


@dataclass(frozen=True)
class Treatment:
    """One case of the study.

    :param name: its key in the journal and the report (``"adaptive"``).
    :param title: its name on the page (``"Adaptive case"``).
    :param helper: the helper agent (:data:`~sb3_teampref.envs.kitchen.helpers.HELPERS`).
    :param plan: the person's plan (:data:`~sb3_teampref.envs.kitchen.plans.PERSON_PLANS`)
        whose suggested action is highlighted; ``None``: the person chooses freely.
    :param seed: the game's reset seed.
    :param instructions: the text shown before the game.
    """

    name: str
    title: str
    helper: str
    plan: str | None
    seed: int
    instructions: str


@dataclass(frozen=True)
class Practice:
    """The practice game of page 4.

    :param helper: its helper agent.
    :param time_limit: seconds.
    :param seed: its reset seed.
    """

    helper: str
    time_limit: float
    seed: int


@dataclass(frozen=True)
class Demo:
    """A demo replay of page 3: a scripted person and a helper that succeed together.

    :param title: its caption.
    :param person: one of :data:`DEMO_PERSONS`.
    :param helper: the helper agent.
    :param seed: the reset seed.
    """

    title: str
    person: str
    helper: str
    seed: int


@dataclass(frozen=True)
class StudyProtocol:
    """A checked protocol (see the module docstring for the keys).

    :param name: the study's name: the file stem, and its folder under the study root.
    :param title: the page's title.
    :param layout: the kitchen.
    :param time_limit: seconds per treatment game.
    :param max_steps: env steps per game.
    :param order: one of :data:`ORDERS`.
    :param welcome: page 1's text.
    :param treatments: Case 1, Case 2.
    :param practice: page 4's game.
    :param demos: page 3's replays.
    :param questionnaire: page 6's items.
    :param source: the protocol's YAML text, kept with each participant.
    """

    name: str
    title: str
    layout: KitchenLayout
    time_limit: float
    max_steps: int
    order: str
    welcome: str
    treatments: tuple[Treatment, ...]
    practice: Practice
    demos: tuple[Demo, ...]
    questionnaire: tuple[Question, ...]
    source: str

    @property
    def sha256(self) -> str:
        """The hash of :attr:`source`, recorded with each participant."""
        return hashlib.sha256(self.source.encode()).hexdigest()

    def treatment(self, name: str) -> Treatment:
        """The treatment called ``name``."""
        return next(t for t in self.treatments if t.name == name)

    def order_of(self, participant_id: str, index: int) -> tuple[str, ...]:
        """The treatment order :func:`~sb3_teampref.study.participants.enroll` gives a participant: :meth:`order_for`."""
        return self.order_for(index)

    def order_for(self, index: int) -> tuple[str, ...]:
        """The treatment order of the ``index``-th enrolled participant (0 for the first)."""
        names = tuple(t.name for t in self.treatments)
        return names[::-1] if self.order == "counterbalanced" and index % 2 else names


def _studies_dir() -> Path:
    return shipped_data("studies") or Path(__file__).resolve().parents[2] / "zoo_configs" / "studies"


def shipped_protocols() -> list[str]:
    """Names of the protocols shipped in ``zoo_configs/studies/``."""
    return shipped_names(_studies_dir())


def protocol_path(study: str | Path) -> Path:
    """A protocol's file: a ``.yml`` path, or the name of a shipped one (``"team_cooperation"``).

    :raises ProtocolError: when there is no such file, naming it.
    """
    return shipped_yaml(study, _studies_dir(), "study protocol", ProtocolError)


def write_protocol(
    study: str | Path, folder: str | os.PathLike, changes: Mapping[str, Any] | None = None, name: str | None = None
) -> Path:
    """A protocol with some keys changed, written to ``folder``: a variant of a shipped one for a
    trial run, a test or an example. It is not checked here; :func:`load_protocol` checks it.

    :param study: the protocol it starts from: a shipped protocol's name or a ``.yml`` path.
    :param folder: the folder it is written into (it must exist).
    :param changes: the new value of each key, named by its path: ``"a.b"`` for the key ``b``
        of the mapping ``a``, a number for an item of a list (``"treatments.1.helper"``); the
        value ``None`` deletes a mapping's key.
    :param name: the written protocol's name, the file's stem (:func:`load_protocol` takes the
        stem as the study's name); default ``study``'s.
    :return: the file written, ``folder/<name>.yml``.
    :raises ProtocolError: when ``study`` names no protocol.
    :raises KeyError: when a key's path goes through a key the protocol does not have (an
        ``IndexError`` for a list's item it does not have).
    """
    source = protocol_path(study)
    data = yaml.safe_load(source.read_text())
    for key, value in (changes or {}).items():
        *parents, last = key.split(".")
        holder = data
        for part in parents:
            holder = holder[int(part)] if isinstance(holder, list) else holder[part]
        if isinstance(holder, list):
            holder[int(last)] = value
        elif value is None:
            del holder[last]
        else:
            holder[last] = value
    path = Path(folder) / f"{name or source.stem}.yml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


class _Checker:
    """Reads keys of one mapping, raising :class:`ProtocolError` with the file and key path."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, key: str, message: str) -> ProtocolError:
        return ProtocolError(f"{self.where}: {key} {message}")

    def mapping(self, value: Any, key: str, allowed: set[str], required: set[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"must be a mapping with the keys {sorted(allowed)}, got {value!r}")
        for k in value:
            if k not in allowed:
                raise self.fail(key, f"has an unknown key {k!r}{choices_hint(k, allowed)}")
        for k in sorted(required - set(value)):
            raise self.fail(key, f"is missing the key {k!r}")
        return value

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, f"must be non-empty text, got {value!r}")
        return value.strip()

    def seconds(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise self.fail(key, f"must be a number of seconds > 0, got {value!r}")
        return float(value)

    def integer(self, value: Any, key: str, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise self.fail(key, f"must be an integer >= {low}, got {value!r}")
        return value

    def choice(self, value: Any, key: str, valid: list[str]) -> str:
        if value not in valid:
            raise self.fail(key, f"must be one of {valid}, got {value!r}{did_you_mean(value, valid)}")
        return value


def load_protocol(
    study: str | Path, check_demos: Callable[[StudyProtocol], None] | None = None
) -> StudyProtocol | LabellingProtocol:
    """Read and check a protocol; nothing is started.

    A protocol with ``kind: labelling`` is a labelling study's
    (:func:`~sb3_teampref.study.labelling_protocol.check_labelling_protocol`); without ``kind``
    (or ``kind: team``), the team cooperation study's.

    :param study: a shipped protocol's name or a ``.yml`` path.
    :param check_demos: called with the checked protocol; default
        :func:`~sb3_teampref.study.demos.check_demos` (every demo must succeed).
    :raises ProtocolError: naming the file, the key and the bad value.
    """
    path = protocol_path(study)
    source = path.read_text()
    try:
        data = yaml.safe_load(source)
    except yaml.YAMLError as error:
        raise ProtocolError(f"{path}: not valid YAML: {error}") from None
    c = _Checker(str(path))
    kind = data.get("kind", "team") if isinstance(data, Mapping) else "team"
    c.choice(kind, "kind", list(KINDS))
    if kind == "labelling":
        from sb3_teampref.study.labelling_protocol import check_labelling_protocol

        return check_labelling_protocol(path, source, data)
    data = c.mapping(data, "the protocol", _KEYS, _KEYS - {"kind", "order", "practice", "demos"})
    try:
        layout = get_layout(data["layout"])
    except (TypeError, ValueError) as error:
        raise c.fail("layout", f"is bad: {error}") from None
    helpers = sorted(HELPERS)
    if not isinstance(data["treatments"], list):
        raise c.fail("treatments", f"must be a list of treatments, got {data['treatments']!r}")
    treatments: list[Treatment] = []
    for i, raw in enumerate(data["treatments"]):
        key = f"treatments[{i}]"
        raw = c.mapping(raw, key, _TREATMENT_KEYS, _TREATMENT_KEYS - {"plan", "seed"})
        name = raw["name"]
        if not (isinstance(name, str) and _NAME.fullmatch(name)):
            raise c.fail(f"{key}.name", f"must be lower case letters, digits and '_' (at most 32), got {name!r}")
        if name in (t.name for t in treatments):
            raise c.fail(f"{key}.name", f"{name!r} names two treatments")
        plan = raw.get("plan")
        if plan is not None:
            c.choice(plan, f"{key}.plan", sorted(PERSON_PLANS))
        treatments.append(
            Treatment(
                name,
                c.text(raw["title"], f"{key}.title"),
                c.choice(raw["helper"], f"{key}.helper", helpers),
                plan,
                c.integer(raw.get("seed", 0), f"{key}.seed", 0),
                c.text(raw["instructions"], f"{key}.instructions"),
            )
        )
    if not treatments:
        raise c.fail("treatments", "is empty")
    practice_raw = c.mapping(data.get("practice", {}), "practice", _PRACTICE_KEYS, set())
    practice = Practice(
        c.choice(practice_raw.get("helper", "idle"), "practice.helper", helpers),
        c.seconds(practice_raw.get("time_limit", 120), "practice.time_limit"),
        c.integer(practice_raw.get("seed", 0), "practice.seed", 0),
    )
    demos_raw = data.get("demos", [])
    if not isinstance(demos_raw, list):
        raise c.fail("demos", f"must be a list of demos, got {demos_raw!r}")
    demos = []
    for i, raw in enumerate(demos_raw):
        key = f"demos[{i}]"
        raw = c.mapping(raw, key, _DEMO_KEYS, {"title", "person", "helper"})
        demos.append(
            Demo(
                c.text(raw["title"], f"{key}.title"),
                c.choice(raw["person"], f"{key}.person", list(DEMO_PERSONS)),
                c.choice(raw["helper"], f"{key}.helper", helpers),
                c.integer(raw.get("seed", 0), f"{key}.seed", 0),
            )
        )
    if data["questionnaire"] != "paper":
        raise c.fail("questionnaire", f"must be 'paper' (the appendix's 16 items), got {data['questionnaire']!r}")
    if len(treatments) != 2:
        raise c.fail("treatments", f"must list two treatments for the paper's questionnaire, got {len(treatments)}")
    protocol = StudyProtocol(
        name=path.stem,
        title=c.text(data["title"], "title"),
        layout=layout,
        time_limit=c.seconds(data["time_limit"], "time_limit"),
        max_steps=c.integer(data["max_steps"], "max_steps", 1),
        order=c.choice(data.get("order", "counterbalanced"), "order", list(ORDERS)),
        welcome=c.text(data["welcome"], "welcome"),
        treatments=tuple(treatments),
        practice=practice,
        demos=tuple(demos),
        questionnaire=paper_questionnaire([t.name for t in treatments], {t.name: t.title for t in treatments}),
        source=source,
    )
    if check_demos is None:
        from sb3_teampref.study.demos import check_demos
    try:
        check_demos(protocol)
    except ValueError as error:
        raise ProtocolError(f"{path}: {error}") from None
    return protocol
