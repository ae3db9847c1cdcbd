"""The helper agent: the scripted partner of the person in the team cooperation study.

The paper's two treatments differ in the helper:

- :class:`RigidHelper`, the **rigid case** (Specified Orchestration): it executes a fixed plan
  in a fixed order (:data:`~sb3_teampref.envs.kitchen.plans.RIGID_HELPER_PLAN`: one onion into
  the oven, then a dish onto the passing station), whatever the person does; the person is
  given the matching plan (:data:`~sb3_teampref.envs.kitchen.plans.PERSON_PLANS` ``["rigid"]``).
- :class:`AdaptiveHelper`, the **adaptive case**: it follows its own dynamic strategy, choosing
  at every step the sub-task that is still open (onions the oven lacks, a dish on the passing
  station) in an order drawn per episode, so the person has to read it and adapt.

:class:`IdleHelper` stays put (the person alone, e.g. a practice game).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sb3_teampref.envs.kitchen.events import HELPER, PICK, PLACE, task_success
from sb3_teampref.envs.kitchen.layout import COUNTER, DISH_DISPENSER, ONION_DISPENSER, OVEN, PASSING_STATION
from sb3_teampref.envs.kitchen.plans import RIGID_HELPER_PLAN, Task, action_toward, onions_needed, suggested_action
from sb3_teampref.envs.kitchen.rules import STAY

if TYPE_CHECKING:
    from sb3_teampref.envs.kitchen.env import TeamKitchenEnv

__all__ = ["HELPERS", "PRIORITIES", "AdaptiveHelper", "Helper", "IdleHelper", "RigidHelper", "make_helper"]

#: The adaptive helper's orders of sub-tasks: onions before the dish, or the dish first.
PRIORITIES = ("onions_first", "dish_first")


class Helper(ABC):
    """A scripted helper agent: the env asks it for its action before every step."""

    #: The helper's name in :data:`HELPERS`.
    name = "helper"

    def reset(self, env: TeamKitchenEnv) -> None:  # noqa: B027  (optional hook)
        """Called by ``env.reset``, after the kitchen is set up.

        :param env: the kitchen.
        """

    @abstractmethod
    def act(self, env: TeamKitchenEnv) -> int:
        """The helper's action for this step, from the state before it.

        :param env: the kitchen.
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class IdleHelper(Helper):
    """A helper that always stays: the person plays alone."""

    name = "idle"

    def act(self, env: TeamKitchenEnv) -> int:
        return STAY


class RigidHelper(Helper):
    """The rigid case's helper: it carries out a fixed plan in order, then stays.

    A task that cannot be done yet (the passing station holds something, the oven is full) is
    waited for at its tile; the helper never changes its plan.

    :param plan: its tasks; default :data:`~sb3_teampref.envs.kitchen.plans.RIGID_HELPER_PLAN`.
    """

    name = "rigid"

    def __init__(self, plan: Sequence[Task] = RIGID_HELPER_PLAN) -> None:
        self.plan = tuple(plan)

    def act(self, env: TeamKitchenEnv) -> int:
        return suggested_action(env, self.plan, HELPER)

    def __repr__(self) -> str:
        return f"RigidHelper(plan={[str(t) for t in self.plan]})"


class AdaptiveHelper(Helper):
    """The adaptive case's helper: a dynamic strategy that reacts to the kitchen.

    At every step it picks its sub-task from the state:

    - holding an onion: into the oven if it takes one, else onto a free counter;
    - holding a dish (or a soup): onto the passing station;
    - empty-handed, the open sub-tasks in its order of :data:`PRIORITIES`: *onions* while the
      oven lacks onions that nobody carries (:func:`~sb3_teampref.envs.kitchen.plans.onions_needed`),
      *dish* while no soup was delivered and no dish is on the passing station or in a hand;
      with neither open it stays.

    So what it does depends on the person: an onion the person carries is one it does not
    fetch, and a dish the person took from the passing station is replaced only once used.

    :param priority: ``"onions_first"`` or ``"dish_first"``; ``None`` draws one per episode
        from the env's seeded generator.
    """

    name = "adaptive"

    def __init__(self, priority: str | None = None) -> None:
        if priority is not None and priority not in PRIORITIES:
            raise ValueError(f"unknown adaptive helper priority {priority!r}; it is one of {list(PRIORITIES)} or None")
        self.priority = priority
        self.episode_priority = priority or PRIORITIES[0]

    def reset(self, env: TeamKitchenEnv) -> None:
        self.episode_priority = self.priority or PRIORITIES[int(env.np_random.integers(len(PRIORITIES)))]

    def task(self, env: TeamKitchenEnv) -> Task | None:
        """The sub-task it works on now; ``None`` when none is open.

        :param env: the kitchen.
        """
        holding = env.chef(HELPER).holding
        if holding == "onion":
            return Task(PLACE, OVEN, "onion") if any(o.accepts_onion for o in env.ovens.values()) else Task(PLACE, COUNTER)
        if holding is not None:
            return Task(PLACE, PASSING_STATION)
        dish_out = any(item in ("dish", "soup") for item in env.items.values()) or any(
            c.holding in ("dish", "soup") for c in env.chefs
        )
        open_tasks = {
            "onions": onions_needed(env) > 0,
            "dish": not task_success(env.event_log) and not dish_out,
        }
        order = ("onions", "dish") if self.episode_priority == "onions_first" else ("dish", "onions")
        for name in order:
            if open_tasks[name]:
                return Task(PICK, ONION_DISPENSER, "onion") if name == "onions" else Task(PICK, DISH_DISPENSER, "dish")
        return None

    def act(self, env: TeamKitchenEnv) -> int:
        task = self.task(env)
        return STAY if task is None else action_toward(env, HELPER, task)

    def __repr__(self) -> str:
        return f"AdaptiveHelper(priority={self.priority!r})"


#: The shipped helpers by name, for ``gym.make("TeamKitchen-v0", helper=NAME)``.
HELPERS: dict[str, type[Helper]] = {cls.name: cls for cls in (RigidHelper, AdaptiveHelper, IdleHelper)}


def make_helper(helper: str | Helper) -> Helper:
    """A helper from its name in :data:`HELPERS`, or the given one.

    :param helper: ``"rigid"``, ``"adaptive"``, ``"idle"`` or a :class:`Helper`.
    :raises ValueError: for an unknown name, naming it and the known ones.
    """
    if isinstance(helper, Helper):
        return helper
    if isinstance(helper, str) and helper in HELPERS:
        return HELPERS[helper]()
    raise ValueError(f"unknown kitchen helper {helper!r}; the helpers are {sorted(HELPERS)}, a Helper instance, or None")
