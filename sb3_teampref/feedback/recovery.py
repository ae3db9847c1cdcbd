"""The web teacher's sessions read back from its journal, to take back answers after a crash.

A :class:`~sb3_teampref.feedback.web.WebTeacher` journals every session it opens (``"session"``:
its ``queries`` count and its segments file ``session_<run>_<session>.npz``), every answer
(``"label"``) and every timeout (``"timeout"``), each fsynced before the page moves on. When
training dies, :func:`journal_sessions` reads those records back: for the sessions that a resumed
model does not hold, their segments (from the session files) with the answers given so far.
:meth:`~sb3_teampref.TeamPbrlSAC.recover_answers` adds the finished ones to the model, and the
web teacher re-opens an unfinished one with its own segments and answers, so that the page asks
only the queries still unanswered.

Which records count: those of the model's own runs (the run that saved the checkpoint and the
runs it resumed from: ``WebTeacher.past_runs``), for sessions from ``first_session`` on (the
earlier ones are in the model, or in the label file :meth:`~sb3_teampref.TeamPbrlSAC.recover_labels`
takes back first). Another run's records in the same journal are ignored, and so is a last line
cut short by a crash (:func:`~sb3_teampref.localweb.journal.read_journal`). When one session
index was opened by several of the model's runs, the latest one's records count.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.localweb import journal

__all__ = ["JournalSession", "journal_sessions"]

#: The arrays of a session file (``render_states`` only in files written since recovery re-opens sessions).
_SEGMENT_ARRAYS = ("observations", "joint_actions", "true_rewards", "buffer_indices")


@dataclass
class JournalSession:
    """One session as the journal and its segments file hold it.

    :param run: the run that opened it (``WebTeacher.run_id``).
    :param session: its index (the model's ``feedback_sessions`` when it was opened).
    :param queries: its segments, as the teacher was given them (``render_states`` too, where
        the file has them).
    :param labels: ``(n,)`` float32: each answer (0, 0.5, 1; ``NaN`` for a skip or no answer yet).
    :param answered: ``(n,)`` bool: which queries the person answered.
    :param timed_out: a ``"timeout"`` record ended it (its unanswered queries are skips).
    :param segments: the session file.
    """

    run: str
    session: int
    queries: SegmentPairs
    labels: np.ndarray
    answered: np.ndarray
    timed_out: bool
    segments: Path

    @property
    def finished(self) -> bool:
        """Every query answered, or the session timed out: the teacher returned its labels."""
        return self.timed_out or bool(self.answered.all())


def _load_segments(path: Path, journal_path: Path, run: str, session: int, n: int) -> SegmentPairs:
    """A session file's segments; errors name the file."""
    where = f"{journal_path}: session {session} of run {run!r}"
    if not path.is_file():
        raise FileNotFoundError(f"{where} names its segments file {path}, which does not exist: its answers cannot be recovered")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in _SEGMENT_ARRAYS}
            scenes = data["render_states"] if "render_states" in data else None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise ValueError(f"{where}: its segments file {path} is not a whole session file ({error})") from None
    if any(len(array) != n for array in arrays.values()) or (scenes is not None and len(scenes) != n):
        raise ValueError(f"{where}: its segments file {path} does not hold the session's {n} queries")
    return SegmentPairs(**arrays, render_states=scenes)


def journal_sessions(labels_dir: str | Path, journal_name: str, runs: Sequence[str], first_session: int) -> list[JournalSession]:
    """The sessions from ``first_session`` on that the journal holds for these runs, in order.

    Only an unbroken run of indices ``first_session, first_session + 1, ...`` is returned, and
    it stops after the first unfinished session (training waits for a session to finish).

    :param labels_dir: the web teacher's folder.
    :param journal_name: the journal's file name in it.
    :param runs: the model's own runs, oldest first.
    :param first_session: the first session the model does not hold.
    :raises FileNotFoundError: for a session whose segments file is missing, naming it.
    :raises ValueError: for a segments file that is not whole, naming it.
    """
    labels_dir = Path(labels_dir)
    journal_path = labels_dir / journal_name
    if not journal_path.is_file() or not runs:
        return []
    records = journal.read_journal(journal_path)
    own = set(runs)
    opened: dict[int, dict] = {}  # session index -> the latest "session" record of an own run
    for record in records:
        if record.get("event") == "session" and record.get("run") in own and record.get("session", -1) >= first_session:
            opened[int(record["session"])] = record
    found = []
    index = first_session
    while index in opened:
        record = opened[index]
        run, n = record["run"], int(record["queries"])
        queries = _load_segments(labels_dir / record["segments"], journal_path, run, index, n)
        labels, answered, timed_out = np.full(n, np.nan, dtype=np.float32), np.zeros(n, dtype=bool), False
        for other in records:
            if other.get("run") != run or other.get("session") != index:
                continue
            if other.get("event") == "label" and 0 <= other.get("query", -1) < n:
                label = other["label"]
                labels[other["query"]] = np.nan if label == "skip" else float(label)
                answered[other["query"]] = True
            elif other.get("event") == "timeout":
                timed_out = True
        found.append(JournalSession(run, index, queries, labels, answered, timed_out, labels_dir / record["segments"]))
        if not found[-1].finished:
            break
        index += 1
    return found
