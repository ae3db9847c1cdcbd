"""Sub-tasks, plans and how an agent carries them out in the kitchen.

A :class:`Task` is one interaction: *pick* at, *place* at or *deliver* at a kind of tile (the
nearest one the agent can use). A :data:`Plan` is a fixed sequence of tasks. Progress through a
plan is read from the env's event log (:func:`plan_progress`), so it is the same for the env,
a scripted agent and a web page, and :func:`suggested_action` gives the action that advances
the plan now: the move along a shortest path next to the task's tile, the turn to face it,
then ``interact`` (repeated until the interaction happens, e.g. until the soup is ready).

The shipped plans are the rigid case's (Specified Orchestration) pair on the study layout:

- :data:`RIGID_HELPER_PLAN`: the helper puts one onion into the oven, then a dish on the
  passing station;
- :data:`PERSON_PLANS` ``["rigid"]``: the person puts two onions into the oven, takes the dish
  from the passing station (the adaptation), takes the soup and delivers it;
- :data:`PERSON_PLANS` ``["solo"]``: the person does it all alone: three onions, a dish from
  its own, far dish dispenser, the soup, the delivery.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from sb3_teampref.envs.kitchen.events import DELIVER, ITEMS, PERSON, PICK, PLACE, KitchenEvent
from sb3_teampref.envs.kitchen.layout import (
    DISH_DISPENSER,
    FLOOR,
    LEGEND,
    ONION_DISPENSER,
    OVEN,
    PASSING_STATION,
    SERVING_STATION,
    SURFACES,
    Position,
)
from sb3_teampref.envs.kitchen.rules import DIRECTIONS, INTERACT, ONIONS_PER_SOUP, STAY

if TYPE_CHECKING:
    from sb3_teampref.envs.kitchen.env import TeamKitchenEnv

__all__ = [
    "PERSON_PLANS",
    "RIGID_HELPER_PLAN",
    "Plan",
    "Task",
    "action_toward",
    "onions_needed",
    "plan_progress",
    "suggested_action",
]

_TASK_EVENTS = (PICK, PLACE, DELIVER)
_TILES = sorted(set(LEGEND.values()) - {FLOOR})


@dataclass(frozen=True)
class Task:
    """One interaction at a kind of tile, done when the env logs it.

    :param event: ``"pick"``, ``"place"`` or ``"deliver"``.
    :param where: the tile kind (``"onion_dispenser"``, ``"oven"``, ``"passing_station"``, ...).
    :param item: the item picked, placed or delivered; ``None`` for any.
    """

    event: str
    where: str
    item: str | None = None

    def __post_init__(self) -> None:
        if self.event not in _TASK_EVENTS:
            raise ValueError(f"unknown kitchen task event {self.event!r}; a task is one of {list(_TASK_EVENTS)}")
        if self.where not in _TILES:
            raise ValueError(f"unknown kitchen tile {self.where!r} in a task; the tiles are {_TILES}")
        if self.item is not None and self.item not in ITEMS:
            raise ValueError(f"unknown kitchen item {self.item!r} in a task; the items are {list(ITEMS)}")

    def done_by(self, event: KitchenEvent, agent: str) -> bool:
        """Whether ``event`` is this task carried out by ``agent``."""
        return event.agent == agent and event.type == self.event and event.where == self.where and self.item in (None, event.item)

    def __str__(self) -> str:
        return f"{self.event} {self.item or 'item'} at {self.where}"


#: A fixed sequence of tasks, carried out in order.
Plan = tuple[Task, ...]

_ONION = (Task(PICK, ONION_DISPENSER, "onion"), Task(PLACE, OVEN, "onion"))
_FINISH = (Task(PICK, OVEN, "soup"), Task(DELIVER, SERVING_STATION, "soup"))

#: The rigid helper's fixed plan: one onion into the oven, then a dish onto the passing station.
RIGID_HELPER_PLAN: Plan = (*_ONION, Task(PICK, DISH_DISPENSER, "dish"), Task(PLACE, PASSING_STATION, "dish"))
#: The person's plans: ``"rigid"`` goes with :data:`RIGID_HELPER_PLAN` (two onions, the dish
#: from the passing station); ``"solo"`` needs no helper (three onions, its own dish).
PERSON_PLANS: dict[str, Plan] = {
    "rigid": (*_ONION, *_ONION, Task(PICK, PASSING_STATION, "dish"), *_FINISH),
    "solo": (*_ONION, *_ONION, *_ONION, Task(PICK, DISH_DISPENSER, "dish"), *_FINISH),
}


def plan_progress(plan: Sequence[Task], events: Iterable[KitchenEvent], agent: str = PERSON, holding: str | None = None) -> int:
    """The index of the plan's first task not done yet (``len(plan)`` when all are).

    Tasks are matched to ``agent``'s events in order. A *pick* task whose item ``agent``
    already holds (``holding``) counts as done, e.g. an onion taken from a counter instead of
    the dispenser.

    :param plan: the tasks.
    :param events: the episode's events, e.g. ``env.event_log``.
    :param agent: ``"person"`` or ``"helper"``.
    :param holding: what ``agent`` holds now.
    """
    index = 0
    for event in events:
        if index < len(plan) and plan[index].done_by(event, agent):
            index += 1
    while index < len(plan) and plan[index].event == PICK and holding is not None and plan[index].item == holding:
        index += 1
    return index


def suggested_action(env: TeamKitchenEnv, plan: Sequence[Task], agent: str = PERSON) -> int:
    """The action that advances ``agent``'s plan now; ``stay`` once the plan is done.

    The rigid case highlights it for the person. It assumes the plan is followed: an agent who
    strays (e.g. holds an item the next task cannot use) gets the same task's action again.

    :param env: the kitchen (unwrapped).
    :param plan: the agent's plan.
    :param agent: ``"person"`` or ``"helper"``.
    """
    index = plan_progress(plan, env.event_log, agent, env.chef(agent).holding)
    return STAY if index == len(plan) else action_toward(env, agent, plan[index])


def onions_needed(env: TeamKitchenEnv) -> int:
    """Onions still missing for the soups: the ovens' free places less the onions in hands."""
    free = sum(ONIONS_PER_SOUP - oven.onions for oven in env.ovens.values() if oven.accepts_onion)
    return max(0, free - sum(chef.holding == "onion" for chef in env.chefs))


def _usable(env: TeamKitchenEnv, task: Task, pos: Position) -> bool:
    """Whether ``task`` can be done at ``pos`` now (else an agent goes there and waits)."""
    kind = env.layout.kind(pos)
    if kind in SURFACES:
        return (pos not in env.items) if task.event == PLACE else (pos in env.items and task.item in (None, env.items[pos]))
    if kind == OVEN:
        oven = env.ovens[pos]
        return oven.accepts_onion if task.event == PLACE else (oven.ready or oven.cooking)
    return True


def _paths(env: TeamKitchenEnv, start: Position, blocked: set[Position]) -> dict[Position, tuple[int, int]]:
    """For every floor cell reachable from ``start``: its distance and a shortest path's first action."""
    paths = {start: (0, STAY)}
    queue = deque([start])
    while queue:
        pos = queue.popleft()
        distance, first = paths[pos]
        for action, (d_row, d_col) in DIRECTIONS.items():
            nxt = (pos[0] + d_row, pos[1] + d_col)
            if nxt in paths or nxt in blocked or env.layout.kind(nxt) != FLOOR:
                continue
            paths[nxt] = (distance + 1, action if pos == start else first)
            queue.append(nxt)
    return paths


def action_toward(env: TeamKitchenEnv, agent: str, task: Task) -> int:
    """The next action of ``agent`` for ``task`` at the nearest tile it can reach.

    Tiles where the task can be done now come first (an empty counter to place on, an oven
    that takes onions); with none, the agent goes to the nearest tile of the kind and waits
    there, interacting. Paths go around the other agent when they can. ``stay`` when no tile
    of the kind can be reached.

    :param env: the kitchen (unwrapped).
    :param agent: ``"person"`` or ``"helper"``.
    :param task: the task.
    """
    chef = env.chef(agent)
    tiles = env.layout.tiles(task.where)
    for candidates in ([t for t in tiles if _usable(env, task, t)], tiles):
        if chef.faced in candidates:
            return INTERACT
        for blocked in ({env.other(agent).pos}, set()):
            paths = _paths(env, chef.pos, blocked)
            best: tuple[int, int, int] | None = None  # (distance, order, action)
            for order, tile in enumerate(candidates):
                for cell in env.layout.neighbours(tile):
                    if cell not in paths:
                        continue
                    distance, action = paths[cell]
                    if cell == chef.pos:  # next to the tile: turn to face it
                        action = next(a for a, d in DIRECTIONS.items() if (cell[0] + d[0], cell[1] + d[1]) == tile)
                    if best is None or (distance, order) < best[:2]:
                        best = (distance, order, action)
            if best is not None:
                return best[2]
    return STAY
