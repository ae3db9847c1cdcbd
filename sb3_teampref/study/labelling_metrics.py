"""A labelling study participant's metrics, from their folder alone.

From the :class:`~sb3_teampref.feedback.web.WebTeacher`'s journal (``labels/answers.jsonl``),
its session files (``labels/session_*.npz``, which keep each segment's true team rewards) and
``evaluation.json``:

- ``agreement``: over the participant's own answered queries (a repeat is counted once, as its
  first answer; skips left out), the share whose label is the scripted oracle teacher's on the
  same pair: :class:`~sb3_teampref.feedback.teachers.ScriptedTeacher` (the rational teacher,
  ``beta=inf``) with ``ties="equal"``, so an exact tie of the true returns is ``0.5``. An
  "Equal" answer agrees only with such a tie; "Left" or "Right" on a tie disagree;
- ``oracle_ties``: how many of those pairs the oracle calls equal;
- ``response_time_mean``, ``response_time_median``: seconds from one answer to the next in a
  session, the first from the session's start (its record in the journal: so it includes the
  wait for the first query's frames); answers taken back after a crash are left out;
- ``skip_rate``, ``equal_rate``: the shares of the own queries answered Skip, Equal;
- ``repeats``, ``consistency``: the repeated pairs answered (not skipped), and the share of them
  answered as the first time;
- ``team_return_mean``, ``team_return_std``: the trained team's evaluation (``None`` while the
  run is not finished).

A session opened again after a crash counts once: the last record of each query is its answer.
"""

from __future__ import annotations

import json
import math
import os
import statistics
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.feedback.teachers import ScriptedTeacher
from sb3_teampref.feedback.web import read_journal

__all__ = ["LABELLING_METRICS", "LabellingMetrics", "labelling_metrics", "oracle_labels"]

#: The metrics the report tabulates and draws, and their names there.
LABELLING_METRICS = {
    "agreement": "Agreement with the oracle",
    "response_time_median": "Median response time (s)",
    "skip_rate": "Skip rate",
    "equal_rate": "Equal rate",
    "consistency": "Self-consistency (repeats)",
    "team_return_mean": "Evaluated team return",
}


def oracle_labels(true_rewards: np.ndarray) -> np.ndarray:
    """The scripted oracle teacher's labels of segment pairs from their true team rewards.

    :param true_rewards: ``(n_pairs, 2, segment_length)``.
    :return: ``(n_pairs,)``: 0 (first), 1 (second) or 0.5 (an exact tie).
    """
    rewards = np.asarray(true_rewards)
    n, _, steps = rewards.shape
    empty = np.zeros((n, 2, steps, 0), dtype=np.float32)
    pairs = SegmentPairs(empty, empty, rewards, np.zeros((n, 2, 2), dtype=np.int64))
    return ScriptedTeacher(ties="equal").label(pairs)


def _seconds(time: str) -> float:
    return datetime.fromisoformat(time).timestamp()


@dataclass(frozen=True)
class LabellingMetrics:
    """One participant's labelling metrics (see the module docstring).

    :param participant: their id.
    :param condition: their condition.
    :param finished: their run was evaluated.
    :param sessions: the feedback sessions they were shown.
    :param answered: their own queries answered (skips included, repeats not).
    :param labelled: of those, the ones not skipped.
    :param agreement: the share of ``labelled`` that the oracle labels alike.
    :param oracle_ties: pairs of ``labelled`` the oracle calls equal.
    :param skip_rate: skipped / answered.
    :param equal_rate: answered Equal / answered.
    :param response_time_mean: mean seconds per answer.
    :param response_time_median: median seconds per answer.
    :param repeats: repeated pairs answered, not skipped.
    :param consistency: the share of ``repeats`` answered as the first time.
    :param team_return_mean: the trained team's evaluated return.
    :param team_return_std: its standard deviation over the evaluation episodes.
    """

    participant: str
    condition: str
    finished: bool
    sessions: int
    answered: int
    labelled: int
    agreement: float | None
    oracle_ties: int
    skip_rate: float | None
    equal_rate: float | None
    response_time_mean: float | None
    response_time_median: float | None
    repeats: int
    consistency: float | None
    team_return_mean: float | None
    team_return_std: float | None

    def as_dict(self) -> dict[str, Any]:
        """The metrics in JSON types."""
        return asdict(self)


def _share(count: int, total: int) -> float | None:
    return count / total if total else None


def labelling_metrics(folder: str | os.PathLike, participant: str, condition: str) -> LabellingMetrics:
    """The metrics of one participant's folder (``ROOT/<study>/<id>/``).

    :param folder: their folder.
    :param participant: their id.
    :param condition: their condition.
    :raises FileNotFoundError: for a journal session whose segments file is missing, naming it.
    """
    folder = Path(folder)
    labels_dir = folder / "labels"
    records = read_journal(labels_dir) if (labels_dir / "answers.jsonl").is_file() else []
    sessions: dict[int, dict[str, Any]] = {}
    answers: dict[tuple[int, int], dict[str, Any]] = {}
    times: list[float] = []
    previous: dict[int, float] = {}
    for record in records:
        event, index = record.get("event"), record.get("session")
        if event == "session":
            sessions[index] = record
            previous[index] = _seconds(record["time"])
        elif event == "label":
            answers[index, record["query"]] = record
            if "recovered_from" not in record and index in previous:
                now = _seconds(record["time"])
                times.append(now - previous[index])
                previous[index] = now
    own = {key: r for key, r in answers.items() if key[0] in sessions and key[1] < sessions[key[0]]["queries"]}
    labelled = {key: float(r["label"]) for key, r in own.items() if r["label"] != "skip"}
    oracle: dict[tuple[int, int], float] = {}
    for index in sorted({s for s, _ in labelled}):
        path = labels_dir / sessions[index]["segments"]
        if not path.is_file():
            raise FileNotFoundError(f"{path}: the segments of session {index} in {labels_dir / 'answers.jsonl'} are missing")
        with np.load(path) as data:
            truth = oracle_labels(data["true_rewards"])
        oracle.update({(s, q): float(truth[q]) for s, q in labelled if s == index})
    agree = sum(labelled[key] == oracle[key] for key in labelled)
    repeats = [
        (float(r["label"]), own[tuple(r["repeat_of"])]["label"])
        for r in answers.values()
        if "repeat_of" in r and r["label"] != "skip" and own.get(tuple(r["repeat_of"]), {}).get("label", "skip") != "skip"
    ]
    evaluation_file = folder / "evaluation.json"
    evaluation = json.loads(evaluation_file.read_text()) if evaluation_file.is_file() else {}
    mean, std = evaluation.get("team_return_mean"), evaluation.get("team_return_std")
    return LabellingMetrics(
        participant=participant,
        condition=condition,
        finished=bool(evaluation),
        sessions=len(sessions),
        answered=len(own),
        labelled=len(labelled),
        agreement=_share(agree, len(labelled)),
        oracle_ties=sum(v == 0.5 for v in oracle.values()),
        skip_rate=_share(len(own) - len(labelled), len(own)),
        equal_rate=_share(sum(v == 0.5 for v in labelled.values()), len(own)),
        response_time_mean=statistics.fmean(times) if times else None,
        response_time_median=statistics.median(times) if times else None,
        repeats=len(repeats),
        consistency=_share(sum(a == float(b) for a, b in repeats), len(repeats)),
        team_return_mean=None if mean is None or not math.isfinite(mean) else float(mean),
        team_return_std=None if std is None or not math.isfinite(std) else float(std),
    )
