"""The study's questionnaire: the paper's NASA-TLX-inspired items and their Likert scales.

The appendix "User Study Details" lists them. Eight items compare the two treatments on a
**relative** scale from 1 ("Most in Case 1") to 7 ("Most in Case 2"), 4 meaning equal in both:
mental demand (three items), time pressure, efficiency (three items) and frustration. Four
**frustration** items are then asked once per treatment on a scale from 1 ("Minimum
frustration") to 5 ("Maximum frustration"). :func:`paper_questionnaire` builds them for a
protocol's two treatments (Case 1 is the protocol's first treatment, Case 2 its second,
whatever order a participant plays them in); the report's table follows the paper's Table
"User Study Descriptive Statistics for Evaluation" (factor, sub-factor, question focus).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["FRUSTRATION_SCALE", "RELATIVE_SCALE", "Question", "Scale", "check_answers", "paper_questionnaire"]

_ID = re.compile(r"[a-z][a-z0-9_]{0,63}")


@dataclass(frozen=True)
class Scale:
    """A Likert scale of the integers ``low..high``.

    :param low: the smallest answer.
    :param high: the largest answer.
    :param anchors: the words at ``low``, at the middle (or ``""``) and at ``high``.
    """

    low: int
    high: int
    anchors: tuple[str, str, str]

    def __post_init__(self) -> None:
        if not (isinstance(self.low, int) and isinstance(self.high, int) and self.low < self.high):
            raise ValueError(f"a scale is two integers low < high, got {self.low!r}..{self.high!r}")


#: The relative scale between the two cases (Case 1 at 1, Case 2 at 7).
RELATIVE_SCALE = Scale(1, 7, ("Most in Case 1", "Equal in both cases", "Most in Case 2"))
#: The per-case frustration scale.
FRUSTRATION_SCALE = Scale(1, 5, ("Minimum frustration", "", "Maximum frustration"))


@dataclass(frozen=True)
class Question:
    """One questionnaire item.

    :param id: its key in the answers (lower case, digits, ``_``).
    :param factor: the evaluation factor (``"Cognitive Load"``, ...).
    :param subfactor: the study sub-factor (``"Relative Mental Demand"``, ...).
    :param focus: the question focus, the report's row name.
    :param text: the question as the page shows it.
    :param scale: its answers.
    :param treatment: the treatment a per-case item asks about; ``None`` for a relative item.
    """

    id: str
    factor: str
    subfactor: str
    focus: str
    text: str
    scale: Scale
    treatment: str | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.id, str) and _ID.fullmatch(self.id)):
            raise ValueError(f"a question id is lower case letters, digits and '_', got {self.id!r}")

    def as_dict(self) -> dict[str, Any]:
        """The item in JSON types, for the page."""
        return asdict(self)


_RELATIVE = [
    ("mental_overall", "Cognitive Load", "Relative Mental Demand", "Completing the overall task",
     "How mentally demanding was completing the overall task, relatively in the two cases?"),
    ("mental_actions", "Cognitive Load", "Relative Mental Demand", "Generating your actions",
     "How mentally demanding was generating your actions, relatively in the two cases?"),
    ("mental_predict", "Cognitive Load", "Relative Mental Demand", "Predicting Other Agent's actions",
     "How mentally demanding was predicting the actions of the other agent at every step, relatively in the two cases?"),
    ("time_pressure", "Temporal Load", "Relative Time Pressure", "Urgency to generate next action",
     "How hurried or rushed did you feel to come up with your next action at every step, relatively in the two cases?"),
    ("efficiency_task", "Task Performance", "Relative Task Efficiency", "Efficiency in completing Task",
     "How efficient do you think you were in accomplishing the task, relatively in the two cases?"),
    ("efficiency_cooperation", "Task Performance", "Relative Task Efficiency", "Efficiency in cooperation",
     "How efficient do you think you were in cooperating with the other agent to complete the task, relatively in the "
     "two cases? (Cooperating here refers to the ease of working together without any direct communication with your "
     "partner.)"),
    ("efficiency_predict", "Task Performance", "Relative Task Efficiency", "Predicting Other Agent's actions",
     "How efficient do you think you were in predicting what the other agent is going to do at every step, relatively "
     "in the two cases?"),
    ("relative_frustration", "Frustration", "Relative Frustration/ Stress", "Relative Frustration or Stress",
     "How insecure, discouraged, irritated, stressed, and annoyed were you, relatively in the two cases?"),
]  # fmt: skip
_FRUSTRATION = [
    ("decide", "Deciding next action", "Deciding your next action"),
    ("understand", "Understanding other agent's Intention", "Understanding the other agent's next action or intention"),
    ("adapt", "Adapting to other agent", "Adapting to the other agent to ensure task completion"),
    ("rely", "Relying on the other agent", "Relying on the other agent to ensure task completion"),
]


def paper_questionnaire(treatments: Sequence[str], titles: Mapping[str, str]) -> tuple[Question, ...]:
    """The paper's 16 items for two treatments: 8 relative ones, then 4 frustration items per case.

    :param treatments: the protocol's two treatment names, Case 1 first.
    :param titles: each treatment's title on the page (e.g. ``"Adaptive case"``).
    :raises ValueError: unless there are exactly two treatments.
    """
    if len(treatments) != 2:
        raise ValueError(f"the paper's questionnaire compares two treatments, got {list(treatments)}")
    questions = [Question(i, f, s, focus, text, RELATIVE_SCALE) for i, f, s, focus, text in _RELATIVE]
    for case, treatment in enumerate(treatments, 1):
        subfactor = f"Frustration - {titles[treatment]}"
        for key, focus, text in _FRUSTRATION:
            questions.append(
                Question(
                    f"frustration_{treatment}_{key}",
                    "Frustration",
                    subfactor,
                    focus,
                    f"Case {case} ({titles[treatment]}): on a scale of 1-5, rate your frustration: {text}",
                    FRUSTRATION_SCALE,
                    treatment,
                )
            )
    return tuple(questions)


def check_answers(questions: Sequence[Question], answers: Any) -> dict[str, int]:
    """The answers to every item, each an integer on its scale.

    :param questions: the questionnaire.
    :param answers: ``{question id: answer}``.
    :raises ValueError: for a missing, unknown or off-scale answer, naming it.
    """
    if not isinstance(answers, dict):
        raise ValueError(f"answers are an object {{question id: integer}}, got {answers!r}")
    ids = [q.id for q in questions]
    unknown = sorted(set(answers) - set(ids))
    if unknown:
        raise ValueError(f"unknown questions {unknown}")
    missing = [i for i in ids if i not in answers]
    if missing:
        raise ValueError(f"unanswered questions {missing}")
    for q in questions:
        value = answers[q.id]
        if not isinstance(value, int) or isinstance(value, bool) or not q.scale.low <= value <= q.scale.high:
            raise ValueError(f"answer to {q.id!r} must be an integer in [{q.scale.low}, {q.scale.high}], got {value!r}")
    return {i: answers[i] for i in ids}
