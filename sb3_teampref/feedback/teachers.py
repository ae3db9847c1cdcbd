"""Teachers: who labels the queried segment pairs.

A teacher receives a batch of :class:`~sb3_teampref.data.preferences.SegmentPairs` and returns
one label per pair: ``0.0`` when the first segment is preferred, ``1.0`` for the second, ``0.5``
for "equally good" and ``NaN`` for "no label" (the query is skipped; it still counts against
the label budget, as a real person's time does). The scripted teachers read the true team
rewards stored with the segments; a real person can be plugged in by subclassing
:class:`Teacher` (``buffer_indices`` points back to the replay buffer to replay the segments)
or by passing any callable ``queries -> labels``.

:class:`ScriptedTeacher` is the B-Pref benchmark's simulated teacher (Lee et al. 2021), and
:data:`TEACHERS` holds its six presets (``oracle``, ``noisy``, ``mistake``, ``skip``,
``equal``, ``myopic``). The preset ``web`` is a real person labelling in the browser
(:class:`~sb3_teampref.feedback.web.WebTeacher`); :data:`TEACHER_NAMES` lists all seven.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs

__all__ = ["TEACHERS", "TEACHER_NAMES", "CallableTeacher", "OracleTeacher", "ScriptedTeacher", "Teacher", "make_teacher"]


class Teacher(ABC):
    """Base class of teachers.

    :param seed: seed of the teacher's own random generator (tie breaking, noise).
    """

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def seed(self, seed: int | None) -> None:
        """Re-seed the teacher's random generator."""
        self.rng = np.random.default_rng(seed)

    def set_return_scale(self, mean_episode_return: float, segment_length: int, episode_length: int) -> None:
        """Called before each session with the mean true return of recent training episodes;
        teachers with return thresholds rescale them here (default: nothing to do)."""
        return None

    def attach(self, model: Any) -> None:
        """Called by ``TeamPbrlSAC.learn()`` before the first step, with the model; a teacher
        that needs more than the queries (e.g. to replay them) prepares here (default: nothing)."""
        return None

    def recover_sessions(self, first_session: int, margin: int = 0) -> list[Any]:
        """The sessions from ``first_session`` on whose answers this teacher kept outside the model
        (a web teacher's journal: :meth:`~sb3_teampref.feedback.web.WebTeacher.recover_sessions`);
        default: none, a scripted teacher keeps nothing."""
        return []

    def pending_queries(self, session: int) -> SegmentPairs | None:
        """The queries of an interrupted session to ask again at index ``session`` instead of new
        ones (a web teacher after a crash); default: ``None``, draw new queries."""
        return None

    @abstractmethod
    def label(self, queries: SegmentPairs) -> np.ndarray:
        """Labels for a batch of segment pairs, shape ``(n_pairs,)``."""


class ScriptedTeacher(Teacher):
    """B-Pref's scripted teacher: a rational labeller with optional human-like imperfections.

    With segment returns ``R_i = Σ_t γ^(T-1-t) r_t`` (``T`` the segment length):

    * **skip**: queries where both undiscounted returns are below ``θ_skip`` get no label;
    * **rational** (``beta=inf``): the segment with the larger ``R_i``; exact ties uniform
      (``ties="random"``, the paper's appendix C.4; B-Pref labels a tie 0, the first segment)
      or ``0.5`` (``ties="equal"``: what a person shown two equally good segments, e.g. two cars
      stopped in a crash, would say);
      **noisy** (finite ``beta > 0``): label ``~ Bernoulli(softmax(β R)[1])``;
    * **mistake**: each label is flipped with probability ``eps_mistake``;
    * **equal**: pairs whose undiscounted returns differ by less than ``θ_equal`` get ``0.5``.

    Thresholds follow B-Pref: ``θ = ε × (mean true return of the last 10 training episodes) ×
    segment length / episode length``, updated before every session; until then they are 0,
    and, as in B-Pref, nothing is skipped while ``θ_skip <= 0``.
    B-Pref squares ``ε_skip`` when it updates the skip threshold (``ε²``); this class does not.

    :param beta: rationality; ``inf`` is the perfectly rational teacher.
    :param gamma: myopia discount, 1 = not myopic.
    :param eps_mistake: probability of flipping a label.
    :param eps_skip: skip threshold factor.
    :param eps_equal: equal threshold factor.
    :param ties: exact ties of ``R_i`` (rational teacher): ``"random"`` (a coin flip, the paper's;
        B-Pref's ``1 * (R_0 < R_1)`` gives 0) or ``"equal"`` (label ``0.5``). B-Pref's
        ``eps_equal`` does not catch them where returns are negative (its threshold is then below 0), as on MA Highway.
    :param seed: seed of the teacher's random generator.
    """

    #: The rules for exact ties (``ties=``).
    TIE_RULES = ("random", "equal")
    #: A teacher pickled before ``ties`` existed breaks ties at random.
    ties = "random"

    def __init__(
        self,
        beta: float = float("inf"),
        gamma: float = 1.0,
        eps_mistake: float = 0.0,
        eps_skip: float = 0.0,
        eps_equal: float = 0.0,
        ties: str = "random",
        seed: int | None = None,
    ):
        super().__init__(seed)
        if ties not in self.TIE_RULES:
            raise ValueError(f"ties must be one of {self.TIE_RULES}, got {ties!r}")
        self.ties = ties
        if not beta > 0:
            raise ValueError(f"beta must be > 0 (inf: rational), got {beta!r}")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
        for name, eps in (("eps_mistake", eps_mistake), ("eps_skip", eps_skip), ("eps_equal", eps_equal)):
            if not 0.0 <= eps <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {eps!r}")
        self.beta, self.gamma = float(beta), float(gamma)
        self.eps_mistake, self.eps_skip, self.eps_equal = float(eps_mistake), float(eps_skip), float(eps_equal)
        self.threshold_skip = 0.0
        self.threshold_equal = 0.0

    def set_return_scale(self, mean_episode_return: float, segment_length: int, episode_length: int) -> None:
        margin = float(mean_episode_return) * segment_length / episode_length
        self.threshold_skip = self.eps_skip * margin
        self.threshold_equal = self.eps_equal * margin

    def label(self, queries: SegmentPairs) -> np.ndarray:
        rewards = queries.true_rewards.astype(np.float64)  # (n, 2, T)
        returns = rewards.sum(axis=-1)
        T = rewards.shape[-1]
        weighted = (rewards * self.gamma ** np.arange(T - 1, -1, -1)).sum(axis=-1)
        if np.isinf(self.beta):
            labels = (weighted[:, 1] > weighted[:, 0]).astype(np.float32)
            ties = weighted[:, 0] == weighted[:, 1]
            labels[ties] = self.rng.integers(0, 2, size=int(ties.sum())) if self.ties == "random" else 0.5
        else:
            logits = self.beta * (weighted[:, 1] - weighted[:, 0])
            labels = (self.rng.random(len(logits)) < 1.0 / (1.0 + np.exp(-logits))).astype(np.float32)
        flip = self.rng.random(len(labels)) < self.eps_mistake
        labels[flip] = 1.0 - labels[flip]  # an equal label stays equal
        if self.eps_equal > 0:
            labels[np.abs(returns[:, 0] - returns[:, 1]) < self.threshold_equal] = 0.5
        if self.threshold_skip > 0:  # as B-Pref: no skipping before a positive threshold exists
            labels[returns.max(axis=1) < self.threshold_skip] = np.nan
        return labels

    def __repr__(self) -> str:
        return (
            f"ScriptedTeacher(beta={self.beta}, gamma={self.gamma}, eps_mistake={self.eps_mistake}, "
            f"eps_skip={self.eps_skip}, eps_equal={self.eps_equal}, ties={self.ties!r})"
        )


class OracleTeacher(ScriptedTeacher):
    """The scripted oracle of the paper's appendix C.4 (B-Pref's rational teacher).

    ``y = 0`` if the first segment's sum of true rewards is larger, ``y = 1`` if the second's
    is; exact ties are broken uniformly at random.
    """

    def __init__(self, seed: int | None = None):
        super().__init__(seed=seed)


class CallableTeacher(Teacher):
    """Wrap a user callable ``queries -> labels`` (e.g. a labelling UI) as a teacher."""

    def __init__(self, fn: Callable[[SegmentPairs], np.ndarray], seed: int | None = None):
        super().__init__(seed)
        self.fn = fn

    def label(self, queries: SegmentPairs) -> np.ndarray:
        labels = np.asarray(self.fn(queries), dtype=np.float32)
        if labels.shape != (len(queries),):
            raise ValueError(
                f"teacher {self.fn!r} returned labels of shape {labels.shape} for {len(queries)} queries; "
                f"expected ({len(queries)},)"
            )
        return labels


#: B-Pref's teacher presets: name -> ScriptedTeacher parameters.
TEACHERS: dict[str, dict[str, float]] = {
    "oracle": {},
    "noisy": {"beta": 1.0},
    "mistake": {"eps_mistake": 0.1},
    "skip": {"eps_skip": 0.1},
    "equal": {"eps_equal": 0.1},
    "myopic": {"gamma": 0.9},
}
#: Every teacher name ``make_teacher`` takes: the scripted presets and ``"web"``, a person in the
#: browser (:class:`~sb3_teampref.feedback.web.WebTeacher`).
TEACHER_NAMES: tuple[str, ...] = (*TEACHERS, "web")


def make_teacher(
    teacher: str | Teacher | Callable[[SegmentPairs], np.ndarray], seed: int | None = None, **params: Any
) -> Teacher:
    """A teacher from a preset name (with optional parameter overrides), an instance or a callable.

    :param teacher: ``"oracle"``, ``"noisy"``, ``"mistake"``, ``"skip"``, ``"equal"``,
        ``"myopic"``, ``"web"``, a :class:`Teacher`, or a callable ``queries -> labels``.
    :param seed: seed of the teacher's random generator.
    :param params: :class:`ScriptedTeacher` parameters overriding the preset's, e.g.
        ``make_teacher("mistake", eps_mistake=0.2)``; for ``"web"``,
        :class:`~sb3_teampref.feedback.web.WebTeacher`'s (``host``, ``port``, ``token``,
        ``timeout``, ``labels_dir``, ...).
    """
    if isinstance(teacher, Teacher):
        if params:
            raise ValueError(f"teacher_kwargs {sorted(params)} only apply to a teacher given by name")
        return teacher
    if callable(teacher):
        return CallableTeacher(teacher, seed=seed)
    if teacher == "web":
        from sb3_teampref.feedback.web import WebTeacher

        return WebTeacher.from_params(params, seed=seed)
    if teacher not in TEACHERS:
        raise ValueError(f"Unknown teacher {teacher!r}; choose one of {sorted(TEACHER_NAMES)}, a Teacher or a callable")
    unknown = sorted(set(params) - {"beta", "gamma", "eps_mistake", "eps_skip", "eps_equal", "ties"})
    if unknown:
        raise ValueError(
            f"Unknown teacher parameters {unknown}; ScriptedTeacher takes beta, gamma, eps_mistake, eps_skip, eps_equal, ties"
        )
    if teacher == "oracle" and not params:
        return OracleTeacher(seed=seed)
    return ScriptedTeacher(**{**TEACHERS[teacher], **params}, seed=seed)
