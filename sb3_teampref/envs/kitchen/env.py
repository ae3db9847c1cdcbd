"""``TeamKitchen-v0``: the paper's team cooperation game, a two-agent kitchen on a grid.

A modified Overcooked (paper, section "Team Cooperation Human Subject Study" and appendix
"User Study Details"): the person and the helper agent cook one onion soup and deliver it.
:data:`ONIONS_PER_SOUP` (3, as in Overcooked) onions go into the oven, which starts cooking by
itself with the last one; :data:`COOK_TIME` (5) steps later the soup can be taken out into a
dish, and delivering it at the serving station gives the team :data:`DELIVERY_REWARD` (20,
the paper's 20 points for both) and ends the episode.

**Actions.** Each agent has the six actions of :data:`ACTIONS`: up, down, left, right, stay,
interact. A move turns the agent to face its direction and steps there if the cell is free
floor; into a tile or the other agent it only turns (Overcooked's rule), and two agents that
would meet in one cell or swap cells both stay. ``interact`` acts on the tile faced: take from
a dispenser, put down on or take from a counter or the passing station, put an onion into the
oven, take the ready soup with a dish, deliver the soup. The person's interaction is resolved
before the helper's.

**Who acts.** The study's person is a real human and its helper is scripted, so by default the
env holds the helper (``helper="rigid"``, ``"adaptive"``, ``"idle"`` or a
:class:`~sb3_teampref.envs.kitchen.helpers.Helper`) and the action space is the person's
``Discrete(6)``: a browser page sends one key press per step and the helper answers inside
``step``. ``helper=None`` makes the env a plain two-agent game with the joint action
``MultiDiscrete([6, 6])``, ``(person, helper)``, for replays of joint policies or learning both.

**Observation.** A flat ``float32`` vector in ``[0, 1]`` for a policy (:meth:`observe`): per
agent (person, then helper) the row and column scaled to ``[0, 1]``, the facing direction
(one-hot of 4) and the held item (one-hot of onion, dish, soup); per oven its onions over
:data:`ONIONS_PER_SOUP`, the cooking time left over :data:`COOK_TIME` and whether the soup is
ready; per reachable counter and passing station (row by row) the item on it (one-hot of 3).
For a web page, :meth:`state` is the whole kitchen as JSON types and :meth:`to_json` its text.

**Events.** Every pick, place and delivery is a
:class:`~sb3_teampref.envs.kitchen.events.KitchenEvent`: this step's are ``info["events"]``
(as dicts), all of the episode's are :attr:`TeamKitchenEnv.event_log`; ``info`` also carries
``task_success`` and ``adaptation_success``, computed from the log.
"""

from __future__ import annotations

import json
import operator
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_teampref.envs.kitchen.events import (
    AGENTS,
    COOK_START,
    DELIVER,
    HELPER,
    ITEMS,
    PERSON,
    PICK,
    PLACE,
    SOUP_READY,
    KitchenEvent,
    adaptation_success,
    task_success,
)
from sb3_teampref.envs.kitchen.helpers import Helper, make_helper
from sb3_teampref.envs.kitchen.layout import (
    DISH_DISPENSER,
    FLOOR,
    LEGEND,
    ONION_DISPENSER,
    OVEN,
    SERVING_STATION,
    SURFACES,
    KitchenLayout,
    Position,
    get_layout,
)
from sb3_teampref.envs.kitchen.rules import (
    ACTIONS,
    COOK_TIME,
    DELIVERY_REWARD,
    DIRECTIONS,
    DOWN,
    INTERACT,
    LEFT,
    ONIONS_PER_SOUP,
    RIGHT,
    UP,
)

__all__ = [
    "Chef",
    "OvenState",
    "TeamKitchenEnv",
]

_DISPENSED = {ONION_DISPENSER: "onion", DISH_DISPENSER: "dish"}


@dataclass
class Chef:
    """One agent's state.

    :param pos: its cell ``(row, col)``.
    :param facing: the move action it faces (:data:`UP`, :data:`DOWN`, :data:`LEFT`, :data:`RIGHT`).
    :param holding: the held item, or ``None``.
    """

    pos: Position
    facing: int = UP
    holding: str | None = None

    @property
    def faced(self) -> Position:
        """The cell it faces."""
        d_row, d_col = DIRECTIONS[self.facing]
        return self.pos[0] + d_row, self.pos[1] + d_col


@dataclass
class OvenState:
    """One oven's state.

    :param onions: the onions in it.
    :param cook_remaining: the steps of cooking left (0 when not cooking).
    :param ready: whether the soup can be taken out.
    """

    onions: int = 0
    cook_remaining: int = 0
    ready: bool = False

    @property
    def cooking(self) -> bool:
        """Whether the soup is cooking."""
        return self.cook_remaining > 0

    @property
    def accepts_onion(self) -> bool:
        """Whether an onion can go in: not full, not cooking, no soup in it."""
        return self.onions < ONIONS_PER_SOUP and not self.cooking and not self.ready


class TeamKitchenEnv(gym.Env):
    """The team cooperation study's kitchen: a person and a helper agent cook and deliver a soup.

    :param layout: a layout name (``"study"``), an ASCII grid or a
        :class:`~sb3_teampref.envs.kitchen.layout.KitchenLayout`.
    :param helper: who plays the helper agent: ``"rigid"`` (a fixed plan, the rigid case),
        ``"adaptive"`` (its own dynamic strategy, the adaptive case), ``"idle"`` (stays put),
        a :class:`~sb3_teampref.envs.kitchen.helpers.Helper`, or ``None`` for a joint action
        ``(person, helper)``.
    :param render_mode: ``"ansi"`` (text) or ``"rgb_array"`` (an image).
    :param tile_size: pixels per cell of the ``rgb_array`` image.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        layout: str | KitchenLayout = "study",
        helper: str | Helper | None = "rigid",
        render_mode: str | None = None,
        tile_size: int = 32,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; TeamKitchen renders {self.metadata['render_modes']}")
        self.layout = get_layout(layout)
        self.helper = None if helper is None else make_helper(helper)
        self.render_mode = render_mode
        self.tile_size = tile_size
        self.surfaces = self.layout.surfaces()
        self.oven_cells = self.layout.tiles(OVEN)
        n_features = 2 * (2 + 4 + len(ITEMS)) + 3 * len(self.oven_cells) + len(ITEMS) * len(self.surfaces)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(n_features,), dtype=np.float32)
        self.action_space = spaces.Discrete(len(ACTIONS)) if self.helper is not None else spaces.MultiDiscrete([len(ACTIONS)] * 2)
        self.chefs: list[Chef] = []
        self.ovens: dict[Position, OvenState] = {}
        self.items: dict[Position, str] = {}
        self.event_log: list[KitchenEvent] = []
        self.steps = 0
        self.score = 0.0
        self.last_actions: tuple[int, int] | None = None

    # -- queries for policies, plans and pages -------------------------------------------------

    def chef(self, agent: str) -> Chef:
        """The state of ``"person"`` or ``"helper"``."""
        return self.chefs[AGENTS.index(agent)]

    def other(self, agent: str) -> Chef:
        """The state of the agent that is not ``agent``."""
        return self.chefs[1 - AGENTS.index(agent)]

    # -- Gymnasium API ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: both agents at their start cells, empty-handed, facing up.

        :param seed: seeds ``np_random`` (the adaptive helper draws its priority from it).
        :param options: unused.
        :return: the observation and an ``info`` with empty ``events``.
        """
        super().reset(seed=seed)
        self.chefs = [Chef(self.layout.start(0)), Chef(self.layout.start(1))]
        self.ovens = {pos: OvenState() for pos in self.oven_cells}
        self.items = {}
        self.event_log = []
        self.steps = 0
        self.score = 0.0
        self.last_actions = None
        if self.helper is not None:
            self.helper.reset(self)
        return self.observe(), self._info([])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step of both agents: moves, then the oven, then the interactions.

        :param action: the person's action (an index into :data:`~sb3_teampref.envs.kitchen.rules.ACTIONS`),
            or with ``helper=None`` the pair ``(person, helper)``.
        :return: the observation, the reward (:data:`~sb3_teampref.envs.kitchen.rules.DELIVERY_REWARD`
            on a delivery, else 0), ``terminated`` (a soup was delivered), ``truncated``
            (``False``; the registration's ``TimeLimit`` truncates) and ``info`` with this
            step's ``events``, ``score``, ``task_success``, ``adaptation_success``,
            ``person_action`` and ``helper_action``.
        :raises ValueError: for an action that is not an integer in ``0..5``, naming it.
        """
        if not self.chefs:
            raise RuntimeError("TeamKitchen: call reset() before step()")
        if self.helper is None:
            joint = np.asarray(action)
            if joint.shape != (2,):
                raise ValueError(f"TeamKitchen with helper=None takes a joint action (person, helper), got {action!r}")
            actions = (_action_index(joint[0], PERSON), _action_index(joint[1], HELPER))
        else:
            person = _action_index(action, PERSON)
            actions = (person, _action_index(self.helper.act(self), HELPER))
        self.steps += 1
        self._move(actions)
        events = self._cook()
        for agent, act in zip(AGENTS, actions, strict=True):
            if act == INTERACT:
                events += self._interact(agent)
        self.event_log += events
        self.last_actions = actions
        delivered = sum(e.type == DELIVER for e in events)
        reward = DELIVERY_REWARD * delivered
        self.score += reward
        return self.observe(), reward, delivered > 0, False, self._info(events)

    def _info(self, events: list[KitchenEvent]) -> dict[str, Any]:
        info: dict[str, Any] = {
            "events": [e.as_dict() for e in events],
            "score": self.score,
            "task_success": task_success(self.event_log),
            "adaptation_success": adaptation_success(self.event_log),
        }
        if self.last_actions is not None:
            info["person_action"], info["helper_action"] = self.last_actions
        return info

    # -- mechanics -------------------------------------------------------------------------------

    def _move(self, actions: tuple[int, int]) -> None:
        old = [chef.pos for chef in self.chefs]
        wanted = list(old)
        for i, (chef, act) in enumerate(zip(self.chefs, actions, strict=True)):
            if act in DIRECTIONS:
                chef.facing = act
                if self.layout.kind(chef.faced) == FLOOR:
                    wanted[i] = chef.faced
        if wanted[0] == wanted[1] or (wanted[0] == old[1] and wanted[1] == old[0]):
            return  # they would meet or swap: both stay
        for i in (0, 1):
            if wanted[i] == old[1 - i] and wanted[1 - i] == old[1 - i]:
                wanted[i] = old[i]  # into the other agent, which stays
        for chef, pos in zip(self.chefs, wanted, strict=True):
            chef.pos = pos

    def _cook(self) -> list[KitchenEvent]:
        events = []
        for pos, oven in self.ovens.items():
            if oven.cooking:
                oven.cook_remaining -= 1
                if not oven.cooking:
                    oven.ready = True
                    events.append(KitchenEvent(self.steps, SOUP_READY, None, "soup", OVEN, pos))
        return events

    def _interact(self, agent: str) -> list[KitchenEvent]:
        chef = self.chef(agent)
        pos = chef.faced
        kind = self.layout.kind(pos)

        def event(type_: str, item: str) -> KitchenEvent:
            return KitchenEvent(self.steps, type_, agent, item, kind, pos)

        if kind in _DISPENSED and chef.holding is None:
            chef.holding = _DISPENSED[kind]
            return [event(PICK, chef.holding)]
        if kind in SURFACES:
            if chef.holding is not None and pos not in self.items:
                self.items[pos], chef.holding = chef.holding, None
                return [event(PLACE, self.items[pos])]
            if chef.holding is None and pos in self.items:
                chef.holding = self.items.pop(pos)
                return [event(PICK, chef.holding)]
        if kind == OVEN:
            oven = self.ovens[pos]
            if chef.holding == "onion" and oven.accepts_onion:
                chef.holding = None
                oven.onions += 1
                events = [event(PLACE, "onion")]
                if oven.onions == ONIONS_PER_SOUP:
                    oven.cook_remaining = COOK_TIME
                    events.append(event(COOK_START, "soup"))
                return events
            if chef.holding == "dish" and oven.ready:
                chef.holding = "soup"
                self.ovens[pos] = OvenState()
                return [event(PICK, "soup")]
        if kind == SERVING_STATION and chef.holding == "soup":
            chef.holding = None
            return [event(DELIVER, "soup")]
        return []

    # -- observation and state -------------------------------------------------------------------

    def observe(self) -> np.ndarray:
        """The flat observation vector (see the module docstring for its layout)."""
        features: list[float] = []
        for chef in self.chefs:
            features += [chef.pos[0] / (self.layout.height - 1), chef.pos[1] / (self.layout.width - 1)]
            features += [float(chef.facing == d) for d in DIRECTIONS]
            features += [float(chef.holding == item) for item in ITEMS]
        for pos in self.oven_cells:
            oven = self.ovens[pos]
            features += [oven.onions / ONIONS_PER_SOUP, oven.cook_remaining / COOK_TIME, float(oven.ready)]
        for pos in self.surfaces:
            features += [float(self.items.get(pos) == item) for item in ITEMS]
        return np.asarray(features, dtype=np.float32)

    def state(self) -> dict[str, Any]:
        """The whole kitchen in JSON types, for a web page to draw.

        ``grid`` is the layout (start cells shown as floor), ``legend`` its characters,
        ``agents`` the person and the helper, ``items`` what lies on counters and passing
        stations, ``ovens`` each oven, ``events`` the episode's log so far.
        """
        grid = [row.replace("1", ".").replace("2", ".") for row in self.layout.rows]
        return {
            "layout": self.layout.name,
            "height": self.layout.height,
            "width": self.layout.width,
            "grid": grid,
            "legend": {c: kind for c, kind in LEGEND.items() if c not in "12"},
            "actions": list(ACTIONS),
            "agents": [
                {"name": name, "pos": list(chef.pos), "facing": ACTIONS[chef.facing], "holding": chef.holding}
                for name, chef in zip(AGENTS, self.chefs, strict=True)
            ],
            "items": [{"pos": list(pos), "item": item} for pos, item in sorted(self.items.items())],
            "ovens": [
                {"pos": list(pos), "onions": o.onions, "cook_remaining": o.cook_remaining, "ready": o.ready}
                for pos, o in self.ovens.items()
            ],
            "step": self.steps,
            "score": self.score,
            "events": [e.as_dict() for e in self.event_log],
            "task_success": task_success(self.event_log),
            "adaptation_success": adaptation_success(self.event_log),
        }

    def to_json(self) -> str:
        """:meth:`state` as JSON text."""
        return json.dumps(self.state())

    # -- rendering -------------------------------------------------------------------------------

    def render(self) -> str | np.ndarray | None:
        """The kitchen as text (``"ansi"``) or as an ``(H, W, 3)`` image (``"rgb_array"``)."""
        if self.render_mode == "ansi":
            return self._render_text()
        if self.render_mode == "rgb_array":
            return self._render_image()
        return None

    def _render_text(self) -> str:
        arrows = {UP: "^", DOWN: "v", LEFT: "<", RIGHT: ">"}
        marks = {"onion": "o", "dish": "d", "soup": "s", None: " "}
        lines = []
        for row in range(self.layout.height):
            cells = []
            for col in range(self.layout.width):
                pos = (row, col)
                char = self.layout.rows[row][col]
                agent = next((i for i, c in enumerate(self.chefs) if c.pos == pos), None)
                if agent is not None:
                    cells.append(f"{agent + 1}{arrows[self.chefs[agent].facing]}")
                elif char in "12.":
                    cells.append("  ")
                elif pos in self.ovens:
                    oven = self.ovens[pos]
                    cells.append("Vs" if oven.ready else "V~" if oven.cooking else f"V{oven.onions}")
                else:
                    cells.append(char + marks[self.items.get(pos)])
            lines.append("".join(cells))
        lines.append(f"step {self.steps}  score {self.score:g}")
        for i, (name, chef) in enumerate(zip(AGENTS, self.chefs, strict=True)):
            lines.append(f"{name} ({i + 1}) at {chef.pos} facing {ACTIONS[chef.facing]}, holding {chef.holding or 'nothing'}")
        return "\n".join(lines) + "\n"

    def _render_image(self) -> np.ndarray:
        size = self.tile_size
        image = np.zeros((self.layout.height * size, self.layout.width * size, 3), dtype=np.uint8)

        def fill(pos: Position, color: tuple[int, int, int], margin: float = 0.0, box: tuple[float, ...] | None = None) -> None:
            top, left = pos[0] * size, pos[1] * size
            r0, c0, r1, c1 = box or (margin, margin, 1 - margin, 1 - margin)
            image[top + int(r0 * size) : top + int(r1 * size), left + int(c0 * size) : left + int(c1 * size)] = color

        for pos in self.layout.cells():
            fill(pos, _COLORS[self.layout.kind(pos)])
            if self.layout.kind(pos) != FLOOR:
                fill(pos, tuple(int(v * 0.8) for v in _COLORS[self.layout.kind(pos)]), box=(0.9, 0, 1, 1))
        for pos, item in self.items.items():
            fill(pos, _COLORS[item], margin=0.3)
        for pos, oven in self.ovens.items():
            if oven.ready:
                fill(pos, _COLORS["soup"], margin=0.25)
            for k in range(oven.onions if not oven.ready else 0):
                fill(pos, _COLORS["onion"], box=(0.15, 0.1 + 0.28 * k, 0.35, 0.3 + 0.28 * k))
            if oven.cooking:
                done = 1 - oven.cook_remaining / COOK_TIME
                fill(pos, (255, 255, 255), box=(0.7, 0.1, 0.8, 0.1 + 0.8 * done))
        for chef, color in zip(self.chefs, (_COLORS[PERSON], _COLORS[HELPER]), strict=True):
            fill(chef.pos, color, margin=0.12)
            d_row, d_col = DIRECTIONS[chef.facing]
            centre_r, centre_c = 0.5 + 0.3 * d_row, 0.5 + 0.3 * d_col
            fill(chef.pos, (20, 20, 20), box=(centre_r - 0.08, centre_c - 0.08, centre_r + 0.08, centre_c + 0.08))
            if chef.holding:
                fill(chef.pos, _COLORS[chef.holding], margin=0.36)
        return image


_COLORS: dict[str, tuple[int, int, int]] = {
    FLOOR: (230, 226, 214),
    "counter": (168, 128, 88),
    "passing_station": (70, 130, 200),
    ONION_DISPENSER: (214, 180, 60),
    DISH_DISPENSER: (240, 240, 240),
    OVEN: (90, 90, 90),
    SERVING_STATION: (80, 170, 90),
    "onion": (250, 210, 40),
    "dish": (255, 255, 255),
    "soup": (220, 120, 40),
    PERSON: (245, 140, 30),  # the paper's orange human
    HELPER: (140, 70, 170),  # and purple AI agent
}


def _action_index(value: Any, agent: str) -> int:
    """An action as an index into :data:`ACTIONS`; a ``ValueError`` naming a bad one."""
    if isinstance(value, np.generic):  # an entry of a joint action array: say 9, not np.int64(9)
        value = value.item()
    try:
        index = operator.index(value)
    except TypeError:
        index = None
    if index is None or isinstance(value, bool) or not 0 <= index < len(ACTIONS):
        choices = ", ".join(f"{i} {name}" for i, name in enumerate(ACTIONS))
        raise ValueError(f"TeamKitchen: bad {agent} action {value!r}; an action is an integer: {choices}")
    return index
