"""Scripted persons: stand-ins for the study's participant, for tests, demos and simulations.

- :class:`PlanPerson` follows a fixed plan, taking the suggested action at every step: the
  rigid case's participant who sticks to the highlighted plan.
- :class:`ReactivePerson` acts on its own strategy and reads the helper: it fills the oven,
  then takes the helper's dish from the passing station when one is there or on its way
  (adapting), else fetches a dish from its own dispenser.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sb3_teampref.envs.kitchen.events import DELIVER, HELPER, PERSON, PICK, PLACE
from sb3_teampref.envs.kitchen.layout import (
    COUNTER,
    DISH_DISPENSER,
    ONION_DISPENSER,
    OVEN,
    PASSING_STATION,
    SERVING_STATION,
)
from sb3_teampref.envs.kitchen.plans import PERSON_PLANS, Task, action_toward, onions_needed, suggested_action
from sb3_teampref.envs.kitchen.rules import STAY

if TYPE_CHECKING:
    from sb3_teampref.envs.kitchen.env import TeamKitchenEnv

__all__ = ["PlanPerson", "ReactivePerson", "ScriptedPerson"]


class ScriptedPerson(ABC):
    """A scripted person: its action for the env's next step."""

    @abstractmethod
    def act(self, env: TeamKitchenEnv) -> int:
        """The person's action, from the state before the step.

        :param env: the kitchen (unwrapped).
        """


class PlanPerson(ScriptedPerson):
    """A person who follows a fixed plan: the suggested action at every step.

    :param plan: a name in :data:`~sb3_teampref.envs.kitchen.plans.PERSON_PLANS` (``"rigid"``,
        ``"solo"``) or the tasks.
    """

    def __init__(self, plan: str | Sequence[Task] = "rigid") -> None:
        if isinstance(plan, str):
            if plan not in PERSON_PLANS:
                raise ValueError(f"unknown person plan {plan!r}; the plans are {sorted(PERSON_PLANS)}")
            plan = PERSON_PLANS[plan]
        self.plan = tuple(plan)

    def act(self, env: TeamKitchenEnv) -> int:
        return suggested_action(env, self.plan, PERSON)


class ReactivePerson(ScriptedPerson):
    """A person who acts on the state and, if ``adapt``, on the helper's dish.

    Holding a soup: deliver it; a dish: take the soup; an onion: into the oven (onto a counter
    if it is full). Empty-handed: once the oven cooks (or is ready) and no dish is in a
    person's hand, the dish on the passing station, or the one the helper carries there
    (``adapt``), else a dish from the nearest dish dispenser; before that, onions while the
    oven lacks some; else stay.

    :param adapt: whether to use the helper's dish (the paper's adaptation); ``False`` is the
        participant who sticks to their own strategy and takes the bowl from their dispenser.
    """

    def __init__(self, adapt: bool = True) -> None:
        self.adapt = adapt

    def task(self, env: TeamKitchenEnv) -> Task | None:
        """The sub-task it works on now; ``None`` to wait.

        :param env: the kitchen (unwrapped).
        """
        holding = env.chef(PERSON).holding
        if holding == "soup":
            return Task(DELIVER, SERVING_STATION, "soup")
        if holding == "dish":
            return Task(PICK, OVEN, "soup")
        if holding == "onion":
            return Task(PLACE, OVEN, "onion") if any(o.accepts_onion for o in env.ovens.values()) else Task(PLACE, COUNTER)
        if any(o.cooking or o.ready for o in env.ovens.values()):
            helper_dish = env.chef(HELPER).holding == "dish" or "dish" in (
                env.items.get(p) for p in env.layout.tiles(PASSING_STATION)
            )
            if self.adapt and helper_dish:
                return Task(PICK, PASSING_STATION, "dish")
            return Task(PICK, DISH_DISPENSER, "dish")
        if onions_needed(env) > 0:
            return Task(PICK, ONION_DISPENSER, "onion")
        return None

    def act(self, env: TeamKitchenEnv) -> int:
        task = self.task(env)
        return STAY if task is None else action_toward(env, PERSON, task)
