"""The kitchen's event log, and the study's outcome measures computed from it.

Every change the agents make is one :class:`KitchenEvent`: a ``pick`` (an item taken from a
dispenser, a counter, the passing station, or a soup taken from the oven into a dish), a
``place`` (an item put down on a counter or the passing station, or an onion put into the
oven) and a ``deliver`` (a soup handed in at the serving station). The oven adds
``cook_start`` (its last onion went in) and ``soup_ready``. The measures of the paper's study
are read from the log, never guessed from the state:

- :func:`task_success`: a soup was delivered;
- :func:`adaptation_success`: the person took a dish from the passing station (the paper's
  "picked the bowl from the passing station"), that is, used the helper's dish.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from sb3_teampref.envs.kitchen.layout import PASSING_STATION

__all__ = [
    "AGENTS",
    "COOK_START",
    "DELIVER",
    "EVENT_TYPES",
    "HELPER",
    "ITEMS",
    "PERSON",
    "PICK",
    "PLACE",
    "SOUP_READY",
    "KitchenEvent",
    "adaptation_success",
    "task_success",
]

PERSON = "person"
HELPER = "helper"
#: The agents in the order of the joint action: the person first.
AGENTS = (PERSON, HELPER)
#: What an agent can hold.
ITEMS = ("onion", "dish", "soup")

PICK = "pick"
PLACE = "place"
DELIVER = "deliver"
COOK_START = "cook_start"
SOUP_READY = "soup_ready"
EVENT_TYPES = (PICK, PLACE, DELIVER, COOK_START, SOUP_READY)


@dataclass(frozen=True)
class KitchenEvent:
    """One change in the kitchen.

    :param step: the env step it happened in (1 for the first ``step`` after ``reset``).
    :param type: one of :data:`EVENT_TYPES`.
    :param agent: ``"person"`` or ``"helper"``; ``None`` for the oven's own events.
    :param item: ``"onion"``, ``"dish"`` or ``"soup"``.
    :param where: the tile kind it happened at (``"oven"``, ``"passing_station"``, ...).
    :param pos: that tile's ``(row, col)``.
    """

    step: int
    type: str
    agent: str | None
    item: str
    where: str
    pos: tuple[int, int]

    def as_dict(self) -> dict[str, Any]:
        """The event as plain JSON types (``pos`` as a list)."""
        out = asdict(self)
        out["pos"] = list(self.pos)
        return out


def _events(log: Iterable[KitchenEvent | Mapping[str, Any]]) -> list[KitchenEvent]:
    return [e if isinstance(e, KitchenEvent) else KitchenEvent(**{**e, "pos": tuple(e["pos"])}) for e in log]


def task_success(log: Iterable[KitchenEvent | Mapping[str, Any]]) -> bool:
    """Whether a soup was delivered.

    :param log: the events, as :class:`KitchenEvent` or their :meth:`~KitchenEvent.as_dict`.
    """
    return any(e.type == DELIVER for e in _events(log))


def adaptation_success(log: Iterable[KitchenEvent | Mapping[str, Any]]) -> bool:
    """Whether the person took a dish from the passing station.

    :param log: the events, as :class:`KitchenEvent` or their :meth:`~KitchenEvent.as_dict`.
    """
    return any(e.type == PICK and e.agent == PERSON and e.item == "dish" and e.where == PASSING_STATION for e in _events(log))
