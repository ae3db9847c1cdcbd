"""Teachers: who labels the queried segment pairs.

A teacher receives a batch of :class:`~sb3_teampref.data.preferences.SegmentPairs` and returns
one label per pair: ``0.0`` when the first segment is preferred, ``1.0`` for the second, ``0.5``
for "equally good" and ``NaN`` for "no label" (the query is skipped). The scripted teachers
read the true team rewards stored with the segments; a real person can be plugged in by
subclassing :class:`Teacher` and showing them the segments (``buffer_indices`` points back to
the replay buffer).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs

__all__ = ["TEACHERS", "OracleTeacher", "Teacher", "make_teacher"]


class Teacher(ABC):
    """Base class of teachers.

    :param seed: seed of the teacher's own random generator (tie breaking, noise).
    """

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def seed(self, seed: int | None) -> None:
        """Re-seed the teacher's random generator."""
        self.rng = np.random.default_rng(seed)

    @abstractmethod
    def label(self, queries: SegmentPairs) -> np.ndarray:
        """Labels for a batch of segment pairs, shape ``(n_pairs,)``."""


class OracleTeacher(Teacher):
    """The scripted oracle of the paper's appendix C.4 (B-Pref's rational teacher).

    ``y = 0`` if the first segment's sum of true rewards is larger, ``y = 1`` if the second's
    is; exact ties are broken uniformly at random.
    """

    def label(self, queries: SegmentPairs) -> np.ndarray:
        returns = queries.true_rewards.astype(np.float64).sum(axis=-1)  # (n, 2)
        labels = (returns[:, 1] > returns[:, 0]).astype(np.float32)
        ties = returns[:, 0] == returns[:, 1]
        labels[ties] = self.rng.integers(0, 2, size=int(ties.sum()))
        return labels


TEACHERS: dict[str, type[Teacher]] = {"oracle": OracleTeacher}


def make_teacher(teacher: str | Teacher, seed: int | None = None) -> Teacher:
    """A teacher from its name (``"oracle"``) or an instance."""
    if isinstance(teacher, Teacher):
        return teacher
    if teacher not in TEACHERS:
        raise ValueError(f"Unknown teacher {teacher!r}; choose one of {sorted(TEACHERS)} or pass a Teacher instance")
    return TEACHERS[teacher](seed=seed)
