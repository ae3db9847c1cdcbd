"""Kitchen layouts of the team cooperation study: a grid of tiles, parsed from ASCII.

One character per cell (:data:`LEGEND`)::

    X  counter            (an item can be put down and picked up)
    P  passing station    (a counter between the person's and the helper's side)
    O  onion dispenser    (an endless supply of onions)
    D  dish dispenser     (an endless supply of dishes, the paper's bowls)
    V  oven               (takes the onions, cooks the soup)
    S  serving station    (where a soup is delivered)
    .  floor              (where the agents walk)
    1  the person's start (floor)
    2  the helper's start (floor)

The study layout (:data:`LAYOUTS` ``["study"]``, after the paper's Figure 1, drawn in the guide's
page "The team cooperation game") is split down the middle by a row of counters with the oven
and the passing station in it. The person (left) has an onion dispenser, the serving station
and, far down, a dish dispenser; the helper (right) has its own onion dispenser and a dish
dispenser close to the passing station. Both reach the oven. The person can cook and deliver
alone, or take the dish the helper puts on the passing station, which saves the long walk to
the far dish dispenser.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

__all__ = [
    "COUNTER",
    "DISH_DISPENSER",
    "FLOOR",
    "LAYOUTS",
    "LEGEND",
    "ONION_DISPENSER",
    "OVEN",
    "PASSING_STATION",
    "SERVING_STATION",
    "SURFACES",
    "KitchenLayout",
    "get_layout",
]

FLOOR = "floor"
COUNTER = "counter"
PASSING_STATION = "passing_station"
ONION_DISPENSER = "onion_dispenser"
DISH_DISPENSER = "dish_dispenser"
OVEN = "oven"
SERVING_STATION = "serving_station"

#: The layout characters and the tile kind each stands for (``1`` and ``2`` are floor).
LEGEND: dict[str, str] = {
    ".": FLOOR,
    "1": FLOOR,
    "2": FLOOR,
    "X": COUNTER,
    "P": PASSING_STATION,
    "O": ONION_DISPENSER,
    "D": DISH_DISPENSER,
    "V": OVEN,
    "S": SERVING_STATION,
}
#: The tile kinds an item can be put down on and picked up from.
SURFACES = (COUNTER, PASSING_STATION)

#: The shipped layouts by name, as ASCII grids; see the module docstring for the study layout.
LAYOUTS: dict[str, str] = {
    "study": """
XXXXXXXXX
O...V...D
X.1.X.2.X
S...P...O
X...X...X
X...X...X
XDXXXXXXX
""",
}

Position = tuple[int, int]


@dataclass(frozen=True)
class KitchenLayout:
    """A parsed kitchen: the tile kind of every cell and the two start cells.

    :param name: the layout's name (``"custom"`` for a grid given as text).
    :param rows: the grid, one string per row, in the characters of :data:`LEGEND`.
    """

    name: str
    rows: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.rows or any(len(row) != len(self.rows[0]) for row in self.rows):
            raise ValueError(f"kitchen layout {self.name!r}: rows must be non-empty and of one length, got {list(self.rows)}")
        unknown = sorted({c for row in self.rows for c in row} - set(LEGEND))
        if unknown:
            raise ValueError(f"kitchen layout {self.name!r}: unknown characters {unknown}; the legend is {sorted(LEGEND)}")
        for start in "12":
            count = sum(row.count(start) for row in self.rows)
            if count != 1:
                raise ValueError(f"kitchen layout {self.name!r}: needs exactly one {start!r} (start cell), found {count}")
        for row, col in self.cells():
            on_edge = row in (0, self.height - 1) or col in (0, self.width - 1)
            if on_edge and self.kind((row, col)) == FLOOR:
                raise ValueError(f"kitchen layout {self.name!r}: floor at the edge {(row, col)}; wall the kitchen in")
        for kind in (ONION_DISPENSER, DISH_DISPENSER, OVEN, SERVING_STATION):
            if not self.tiles(kind):
                raise ValueError(f"kitchen layout {self.name!r}: has no {kind} ({_CHAR[kind]!r})")

    @classmethod
    def parse(cls, text: str, name: str = "custom") -> KitchenLayout:
        """Parse a layout from its ASCII grid (blank lines and surrounding whitespace ignored).

        :param text: the grid, one row per line.
        :param name: the layout's name.
        """
        return cls(name=name, rows=tuple(line.strip() for line in text.strip().splitlines() if line.strip()))

    @property
    def height(self) -> int:
        return len(self.rows)

    @property
    def width(self) -> int:
        return len(self.rows[0])

    def cells(self) -> Iterator[Position]:
        """Every cell, row by row."""
        for row in range(self.height):
            for col in range(self.width):
                yield row, col

    def kind(self, pos: Position) -> str:
        """The tile kind at a cell."""
        return LEGEND[self.rows[pos[0]][pos[1]]]

    def tiles(self, kind: str) -> list[Position]:
        """The cells of one tile kind, row by row."""
        return [pos for pos in self.cells() if self.kind(pos) == kind]

    def start(self, agent: int) -> Position:
        """The start cell of agent 0 (the person, ``1``) or 1 (the helper, ``2``)."""
        char = "12"[agent]
        return next(pos for pos in self.cells() if self.rows[pos[0]][pos[1]] == char)

    def neighbours(self, pos: Position) -> list[Position]:
        """The cells next to ``pos`` (up, down, left, right) inside the grid."""
        row, col = pos
        around = ((row - 1, col), (row + 1, col), (row, col - 1), (row, col + 1))
        return [(r, c) for r, c in around if 0 <= r < self.height and 0 <= c < self.width]

    def surfaces(self) -> list[Position]:
        """The counters and passing stations that an agent can reach (next to some floor)."""
        return [
            pos for pos in self.cells() if self.kind(pos) in SURFACES and any(self.kind(n) == FLOOR for n in self.neighbours(pos))
        ]


_CHAR = {kind: char for char, kind in LEGEND.items() if kind != FLOOR}


def get_layout(layout: str | KitchenLayout) -> KitchenLayout:
    """A layout by name (:data:`LAYOUTS`), an ASCII grid (text with a line break) or as given.

    :param layout: a name such as ``"study"``, a grid, or a :class:`KitchenLayout`.
    :raises ValueError: for an unknown name, naming it and the shipped layouts.
    """
    if isinstance(layout, KitchenLayout):
        return layout
    if not isinstance(layout, str):
        raise TypeError(f"kitchen layout must be a name, a grid string or a KitchenLayout, got {layout!r}")
    if "\n" in layout:
        return KitchenLayout.parse(layout)
    if layout not in LAYOUTS:
        raise ValueError(f"unknown kitchen layout {layout!r}; the shipped layouts are {sorted(LAYOUTS)}, or pass an ASCII grid")
    return KitchenLayout.parse(LAYOUTS[layout], name=layout)
