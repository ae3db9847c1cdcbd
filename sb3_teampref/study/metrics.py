"""A participant's metrics, computed from their journal alone.

Per game (each treatment, and the practice), as the paper's section "Team Cooperation Human
Subject Study" defines them:

- ``task_success``: a soup was delivered (the env's event log, journaled at the game's end);
- ``adaptation_success``: the person took the dish from the passing station;
- ``total_time``: seconds from the first to the last action;
- ``active_session_time``: seconds from the page's entry to the game's end (or the last record
  of the page, when the participant left without finishing), less the time spent reading the
  instructions (from the entry to the game's start): so from the start to the end;
- ``mean_time_to_next_action``: the mean of the seconds between one action and the next, the
  first counted from the game's start;
- ``actions``, ``steps``, ``score``, ``end_reason``: what happened.

Times are the journal's: the server's clock when a record was taken (a time limit's
``game_end`` carries the deadline). :func:`participant_metrics` reads one journal;
:func:`questionnaire_answers` its answers.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from sb3_teampref.localweb import read_journal

__all__ = ["TIME_METRICS", "GameMetrics", "participant_metrics", "questionnaire_answers"]

#: The timing metrics, in seconds, and their names in the report.
TIME_METRICS = {
    "total_time": "Total Time (s)",
    "active_session_time": "Active Session Time (s)",
    "mean_time_to_next_action": "Mean time to next action (s)",
}


def _seconds(time: str) -> float:
    return datetime.fromisoformat(time).timestamp()


@dataclass(frozen=True)
class GameMetrics:
    """One participant's metrics in one game (see the module docstring).

    :param participant: their id.
    :param game: the treatment's name, or ``"practice"``.
    :param round: 1 or 2 for a treatment in the participant's order; 0 for the practice.
    :param finished: whether the game reached its end (``game_end`` is in the journal).
    :param end_reason: why it ended, ``None`` when it did not.
    :param task_success: a soup was delivered.
    :param adaptation_success: the dish was taken from the passing station.
    :param actions: the person's actions.
    :param steps: the env's steps at the end.
    :param score: the points at the end.
    :param total_time: seconds from the first to the last action (0 with fewer than two).
    :param active_session_time: seconds from the game's start to its end.
    :param mean_time_to_next_action: mean seconds between consecutive actions, the first from
        the start; ``None`` without an action.
    :param instruction_time: seconds from the page's entry to the game's start.
    """

    participant: str
    game: str
    round: int
    finished: bool
    end_reason: str | None
    task_success: bool
    adaptation_success: bool
    actions: int
    steps: int
    score: float
    total_time: float | None
    active_session_time: float | None
    mean_time_to_next_action: float | None
    instruction_time: float | None

    def as_dict(self) -> dict[str, Any]:
        """The metrics in JSON types."""
        return asdict(self)


def participant_metrics(journal: str | os.PathLike, participant: str | None = None) -> list[GameMetrics]:
    """The metrics of every game a journal holds, in the order played.

    :param journal: a participant's ``journal.jsonl``.
    :param participant: their id; default the journal's ``session`` record's.
    :raises ValueError: for a journal without a ``session`` record, naming it.
    """
    records = read_journal(journal)
    session = next((r for r in records if r.get("event") == "session"), None)
    if session is None:
        raise ValueError(f"{journal}: not a study journal (no 'session' record)")
    participant = participant or session["participant"]
    order = list(session["order"])
    games: dict[str, dict[str, Any]] = {}
    current: dict[str, Any] | None = None  # the game of the page being shown
    for record in records:
        event = record.get("event")
        if event == "page":
            kind = record.get("page")
            name = "practice" if kind == "practice" else record.get("treatment") if kind == "treatment" else None
            current = None
            if name is not None:
                current = games.setdefault(name, {"entry": record["time"], "start": None, "actions": [], "end": None})
        elif event in ("game_start", "action", "game_end") and current is not None:
            if event == "game_start":
                current["start"] = record["time"]
            elif event == "action":
                current["actions"].append(record)
            else:
                current["end"] = record
        if current is not None:
            current["last"] = record["time"]
    metrics = []
    for name, game in games.items():
        end, actions, start = game["end"], game["actions"], game["start"]
        times = [_seconds(a["time"]) for a in actions]
        t_start = None if start is None else _seconds(start)
        t_end = _seconds(end["time"]) if end is not None else _seconds(game["last"])
        gaps = [b - a for a, b in zip([t_start, *times[:-1]], times, strict=True) if a is not None] if times else []
        metrics.append(
            GameMetrics(
                participant=participant,
                game=name,
                round=order.index(name) + 1 if name in order else 0,
                finished=end is not None,
                end_reason=None if end is None else end["reason"],
                task_success=bool(end and end["task_success"]),
                adaptation_success=bool(end and end["adaptation_success"]),
                actions=len(actions),
                steps=actions[-1]["step"] if actions else 0,
                score=float(actions[-1]["score"]) if actions else 0.0,
                total_time=times[-1] - times[0] if len(times) >= 2 else (0.0 if times else None),
                active_session_time=None if t_start is None else t_end - t_start,
                mean_time_to_next_action=sum(gaps) / len(gaps) if gaps else None,
                instruction_time=None if t_start is None else t_start - _seconds(game["entry"]),
            )
        )
    return metrics


def questionnaire_answers(journal: str | os.PathLike) -> dict[str, int] | None:
    """The questionnaire's answers in a journal, ``None`` when it was not answered.

    :param journal: a participant's ``journal.jsonl``.
    """
    answers = [r["answers"] for r in read_journal(Path(journal)) if r.get("event") == "answers"]
    return answers[-1] if answers else None
