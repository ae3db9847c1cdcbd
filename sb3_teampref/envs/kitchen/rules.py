"""The rules of the kitchen game: the actions, the recipe and the reward."""

from __future__ import annotations

__all__ = [
    "ACTIONS",
    "COOK_TIME",
    "DELIVERY_REWARD",
    "DIRECTIONS",
    "DOWN",
    "INTERACT",
    "LEFT",
    "ONIONS_PER_SOUP",
    "RIGHT",
    "STAY",
    "UP",
]

#: The action names, by index: both agents have the same six.
ACTIONS = ("up", "down", "left", "right", "stay", "interact")
UP, DOWN, LEFT, RIGHT, STAY, INTERACT = range(len(ACTIONS))
#: The ``(row, col)`` step of each move action.
DIRECTIONS: dict[int, tuple[int, int]] = {UP: (-1, 0), DOWN: (1, 0), LEFT: (0, -1), RIGHT: (0, 1)}
#: Onions a soup needs (3, as in Overcooked); the oven starts cooking when the last goes in.
ONIONS_PER_SOUP = 3
#: Steps after the last onion until the soup can be taken out with a dish.
COOK_TIME = 5
#: The team reward for a delivered soup (the paper: 20 points for both).
DELIVERY_REWARD = 20.0
