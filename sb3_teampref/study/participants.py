"""Participants: each with their own token, treatment order and folder, never overwritten.

A study's folder is ``ROOT/<study name>/``; a participant's is ``ROOT/<study name>/<id>/`` with

- ``participant.json``: the id, the token of their page, their treatment order, their
  enrolment index and the protocol's hash;
- ``protocol.yml``: the protocol they ran, as it was;
- ``journal.jsonl``: every page transition, action and answer (written by the session).

:func:`enroll` makes the folder exclusively: a second enrolment with the same id fails, so a
participant's data is never overwritten. The ``k``-th participant enrolled (counting the
folders already there) gets :meth:`~sb3_teampref.study.protocol.StudyProtocol.order_for` ``(k)``:
with ``order: counterbalanced`` the two orders alternate.
"""

from __future__ import annotations

import json
import os
import re
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.localweb import utc_now
from sb3_teampref.study.protocol import StudyProtocol

if TYPE_CHECKING:
    from sb3_teampref.study.labelling_protocol import LabellingProtocol

__all__ = ["ID_PATTERN", "JOURNAL_NAME", "PARTICIPANT_FILE", "Participant", "ParticipantError", "enroll", "enrolled"]

PARTICIPANT_FILE = "participant.json"
JOURNAL_NAME = "journal.jsonl"
#: A participant id: letters, digits, ``-`` and ``_`` (at most 32, a letter or digit first).
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,31}")


class ParticipantError(ValueError):
    """A bad participant id, or one already enrolled."""


@dataclass(frozen=True)
class Participant:
    """One enrolled participant.

    :param id: e.g. ``"P01"``.
    :param folder: their folder.
    :param token: the secret of their page's URL.
    :param order: the treatment names in the order they play them.
    :param index: their enrolment index in the study (0 for the first).
    """

    id: str
    folder: Path
    token: str
    order: tuple[str, ...]
    index: int

    @property
    def journal(self) -> Path:
        """Their journal file."""
        return self.folder / JOURNAL_NAME


def enroll(protocol: StudyProtocol | LabellingProtocol, participant_id: str, root: str | os.PathLike) -> Participant:
    """Make a new participant's folder, token and treatment order.

    :param protocol: the study (a labelling study records the participant's condition as their order).
    :param participant_id: letters, digits, ``-`` and ``_`` (at most 32), e.g. ``"P01"``.
    :param root: the folder that holds the studies' folders.
    :raises ParticipantError: for a bad id, or one that already has a folder (it is kept as is).
    """
    if not (isinstance(participant_id, str) and ID_PATTERN.fullmatch(participant_id)):
        raise ParticipantError(
            f"a participant id is letters, digits, '-' and '_' (at most 32, a letter or digit first), got {participant_id!r}"
        )
    study = Path(root) / protocol.name
    study.mkdir(parents=True, exist_ok=True)
    index = sum((p / PARTICIPANT_FILE).is_file() for p in study.iterdir() if p.is_dir())
    order = protocol.order_of(participant_id, index)  # a labelling study refuses an unlisted id here
    folder = study / participant_id
    try:
        folder.mkdir()
    except FileExistsError:
        raise ParticipantError(
            f"participant {participant_id!r} of study {protocol.name!r} already has a folder, {folder}; "
            "a participant's folder is never overwritten: give the next participant a new id"
        ) from None
    participant = Participant(participant_id, folder, secrets.token_urlsafe(24), order, index)
    record = {
        "id": participant.id,
        "token": participant.token,
        "order": list(participant.order),
        "index": index,
        "enrolled": utc_now(),
        "protocol": protocol.name,
        "protocol_sha256": protocol.sha256,
    }
    atomic_write_text(folder / "protocol.yml", protocol.source)
    atomic_write_text(folder / PARTICIPANT_FILE, json.dumps(record, indent=1) + "\n")
    return participant


def enrolled(study_folder: str | os.PathLike) -> list[Participant]:
    """The participants of a study's folder, in enrolment order.

    :param study_folder: ``ROOT/<study name>``.
    :raises FileNotFoundError: when it does not exist, naming it.
    """
    study = Path(study_folder)
    if not study.is_dir():
        raise FileNotFoundError(f"no study folder {study}: no participant has been enrolled there")
    participants = []
    for file in sorted(study.glob(f"*/{PARTICIPANT_FILE}")):
        record = json.loads(file.read_text())
        participants.append(Participant(record["id"], file.parent, record["token"], tuple(record["order"]), record["index"]))
    return sorted(participants, key=lambda p: p.index)
