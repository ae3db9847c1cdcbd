"""One game of the study: the practice game or a treatment, a key press per kitchen step.

A :class:`Game` is shown first (``"brief"``: its instructions, and in the rigid case the
person's plan), played after the participant starts it (``"play"``) and over (``"over"``) when
the soup is delivered, the time limit or the step limit is reached, or the participant ends
the practice. Each action steps ``TeamKitchen`` once: the person's key and the helper's
answer. With a person plan (the rigid case, Specified Orchestration) :meth:`Game.suggested`
is the plan's next action, which the page highlights.
"""

from __future__ import annotations

import time
from typing import Any

from sb3_teampref.envs.kitchen import (
    ACTIONS,
    PERSON_PLANS,
    KitchenLayout,
    TeamKitchenEnv,
    adaptation_success,
    suggested_action,
    task_success,
)

__all__ = ["END_REASONS", "Game", "GameError"]

#: Why a game ended: a soup was delivered, the time or step limit, the participant ended it.
END_REASONS = ("delivered", "time_limit", "step_limit", "ended")


class GameError(ValueError):
    """An action the game cannot take now (the page shows the message)."""


class Game:
    """A game of the study.

    :param name: ``"practice"`` or the treatment's name.
    :param title: its name on the page.
    :param layout: the kitchen.
    :param helper: the helper agent's name.
    :param plan: the person plan whose next action is highlighted, or ``None``.
    :param seed: the reset seed.
    :param time_limit: seconds from the start.
    :param max_steps: env steps.
    :param instructions: the text shown before it starts.
    """

    def __init__(
        self,
        name: str,
        title: str,
        layout: KitchenLayout,
        helper: str,
        plan: str | None,
        seed: int,
        time_limit: float,
        max_steps: int,
        instructions: str,
    ) -> None:
        self.name, self.title, self.helper, self.plan, self.seed = name, title, helper, plan, seed
        self.time_limit, self.max_steps, self.instructions = time_limit, max_steps, instructions
        self.env = TeamKitchenEnv(layout, helper=helper)
        self.env.reset(seed=seed)
        self.status = "brief"
        self.started_at: float | None = None  # time.time() at the start
        self.end_reason: str | None = None

    @property
    def deadline(self) -> float | None:
        """The time (``time.time()``) the time limit is reached; ``None`` before the start."""
        return None if self.started_at is None else self.started_at + self.time_limit

    def start(self) -> bool:
        """Start the clock; ``False`` when it had started already (a retried request)."""
        if self.status != "brief":
            return False
        self.status, self.started_at = "play", time.time()
        return True

    def expired(self, now: float | None = None) -> bool:
        """Whether a playing game is past its time limit."""
        return self.status == "play" and (time.time() if now is None else now) >= self.deadline

    def end(self, reason: str) -> dict[str, Any]:
        """End the game; return its journal record's fields."""
        if reason not in END_REASONS:
            raise ValueError(f"unknown end reason {reason!r}; one of {END_REASONS}")
        self.status, self.end_reason = "over", reason
        return {
            "event": "game_end",
            "game": self.name,
            "reason": reason,
            "steps": self.env.steps,
            "score": self.env.score,
            "task_success": self.task_success,
            "adaptation_success": self.adaptation_success,
        }

    @property
    def task_success(self) -> bool:
        """Whether a soup was delivered (from the event log)."""
        return task_success(self.env.event_log)

    @property
    def adaptation_success(self) -> bool:
        """Whether the person took the dish from the passing station (from the event log)."""
        return adaptation_success(self.env.event_log)

    def suggested(self) -> int | None:
        """The highlighted action: the person plan's next one; ``None`` without a plan."""
        if self.plan is None or self.status != "play":
            return None
        return suggested_action(self.env, PERSON_PLANS[self.plan])

    def act(self, step: Any, action: Any) -> dict[str, Any] | None:
        """Take the person's action at ``step``; return the action's journal record.

        :param step: the step the page showed (``env.steps`` before the action).
        :param action: an index into :data:`~sb3_teampref.envs.kitchen.rules.ACTIONS`.
        :return: ``None`` for a retried request (the action of ``step`` was taken already).
        :raises GameError: when the game is not being played, or ``step`` is another one.
        """
        if self.status != "play":
            raise GameError(f"game {self.name!r} is {'not started' if self.status == 'brief' else 'over'}")
        if not isinstance(action, int) or isinstance(action, bool) or not 0 <= action < len(ACTIONS):
            raise GameError(f"action must be an integer in [0, {len(ACTIONS) - 1}], got {action!r}")
        if not isinstance(step, int) or isinstance(step, bool):
            raise GameError(f"step must be an integer, got {step!r}")
        if step == self.env.steps - 1 and self.env.last_actions is not None and self.env.last_actions[0] == action:
            return None
        if step != self.env.steps:
            raise GameError(f"step {step} is not the game's step {self.env.steps}")
        suggested = self.suggested()
        _, _, terminated, _, info = self.env.step(action)
        return {
            "event": "action",
            "game": self.name,
            "step": self.env.steps,
            "action": ACTIONS[action],
            "helper_action": ACTIONS[info["helper_action"]],
            "suggested": None if suggested is None else ACTIONS[suggested],
            "events": info["events"],
            "score": info["score"],
            "delivered": bool(terminated),
        }

    def view(self) -> dict[str, Any]:
        """The game for the page, in JSON types."""
        kitchen = self.env.state()
        kitchen.pop("events")
        left = None if self.deadline is None else max(0.0, self.deadline - time.time())
        return {
            "name": self.name,
            "title": self.title,
            "status": self.status,
            "instructions": self.instructions,
            "helper": self.helper,
            "plan": None if self.plan is None else [str(task) for task in PERSON_PLANS[self.plan]],
            "kitchen": kitchen,
            "suggested": self.suggested(),
            "time_limit": self.time_limit,
            "seconds_left": None if left is None else round(left if self.status == "play" else 0.0, 1),
            "max_steps": self.max_steps,
            "end_reason": self.end_reason,
        }
