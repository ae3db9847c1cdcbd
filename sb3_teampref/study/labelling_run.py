"""One labelling study participant's run: their pages, then a TeamPbrlSAC trained on their labels.

:func:`run_participant` serves the consent and instruction pages
(:mod:`~sb3_teampref.study.labelling_session`), and once the participant reaches the labelling
page trains the team of their condition (the protocol's assignment) with a
:class:`~sb3_teampref.feedback.web.WebTeacher`, evaluates it and enters the end page. Everything
goes to the participant's folder, ``ROOT/<study>/<id>/`` (:data:`FOLDER_FILES`):

- ``participant.json``, ``protocol.yml``, ``journal.jsonl``: as in every study
  (:mod:`~sb3_teampref.study.participants`); the journal holds the pages, the consent, the
  training's start, resume and end records;
- ``labels/``: the WebTeacher's journal ``answers.jsonl`` (each answer fsynced, the repeated
  pairs marked) and each session's segments;
- ``labels.npz``: the model's labelled queries, written after every session;
- ``checkpoints/``: whole checkpoints (:class:`~sb3_teampref.algorithms.checkpoint.TeamCheckpointCallback`)
  after every ``feedback_freq`` steps;
- ``model.zip``: the trained model; ``evaluation.json``: its evaluated team return.

A participant's folder is made once (:func:`~sb3_teampref.study.participants.enroll`): a second
run of the same id is refused. After a crash, ``resume=True`` goes on from the folder's latest
checkpoint through :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`, which takes back
the answers only the WebTeacher's journal holds (``TeamPbrlSAC.recover_answers``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, latest_checkpoint, load_checkpoint
from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC
from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.feedback.web import WebTeacher
from sb3_teampref.localweb import read_journal
from sb3_teampref.study.labelling_protocol import LabellingProtocol
from sb3_teampref.study.labelling_session import LabellingServer, LabellingSession
from sb3_teampref.study.participants import PARTICIPANT_FILE, Participant, ParticipantError

__all__ = ["EVALUATION_FILE", "FOLDER_FILES", "MODEL_FILE", "build_model", "resumable_participant", "run_participant"]

MODEL_FILE = "model.zip"
EVALUATION_FILE = "evaluation.json"
#: What a participant's folder holds beside the study's own files (journal, participant, protocol).
FOLDER_FILES = {"labels": "labels", "preferences": "labels.npz", "checkpoints": "checkpoints", "model": MODEL_FILE}


def build_model(protocol: LabellingProtocol, folder: Path, condition: str, host: str = "127.0.0.1") -> TeamPbrlSAC:
    """The participant's TeamPbrlSAC: the protocol's hyperparams and seed, the condition's human
    side, a WebTeacher journalling to ``folder/labels``.

    :param protocol: the study.
    :param folder: the participant's folder.
    :param condition: their condition.
    :param host: the address the labelling page listens on.
    """
    folder = folder.resolve()  # the teacher and the label file keep absolute paths: a resume finds them anywhere
    teacher = WebTeacher(
        host=host,
        timeout=protocol.session_timeout,
        labels_dir=folder / FOLDER_FILES["labels"],
        repeat_pairs=protocol.repeated_pairs,
        seed=protocol.seed,
    )
    try:
        return TeamPbrlSAC(
            protocol.domain,
            teacher=teacher,
            preferences_path=str(folder / FOLDER_FILES["preferences"]),
            seed=protocol.seed,
            **protocol.env_kwargs(condition),
            **protocol.hyperparams,
        )
    except BaseException:
        teacher.close()
        raise


def resumable_participant(protocol: LabellingProtocol, participant_id: str, root: str | Path) -> tuple[Participant, Path]:
    """An enrolled participant whose run a crash cut short, and the checkpoint to resume it from.

    :raises ParticipantError: when they have no folder, their run is finished, or no checkpoint
        was written yet, saying which.
    """
    folder = Path(root) / protocol.name / participant_id
    record_file = folder / PARTICIPANT_FILE
    if not record_file.is_file():
        raise ParticipantError(f"participant {participant_id!r} of study {protocol.name!r} has no folder {folder} to resume")
    if (folder / MODEL_FILE).exists():
        raise ParticipantError(
            f"participant {participant_id!r} of study {protocol.name!r} finished their run: {folder / MODEL_FILE}"
        )
    checkpoint = latest_checkpoint(folder / FOLDER_FILES["checkpoints"])
    if checkpoint is None:
        raise ParticipantError(
            f"participant {participant_id!r} has no checkpoint in {folder / FOLDER_FILES['checkpoints']} to resume from"
        )
    record = json.loads(record_file.read_text())
    return Participant(record["id"], folder, record["token"], tuple(record["order"]), record["index"]), checkpoint


def run_participant(
    protocol: LabellingProtocol,
    participant: Participant,
    host: str = "127.0.0.1",
    port: int = 0,
    resume_from: Path | None = None,
    on_url: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Serve the participant's pages, train on their labels once they reach the labelling page,
    save, evaluate and enter the end page.

    :param protocol: the study.
    :param participant: the enrolled participant (their condition is their recorded order).
    :param host: the address both pages listen on.
    :param port: the study page's TCP port (0: a free one); the labelling page takes a free one.
    :param resume_from: a checkpoint of their run to go on from (:func:`resumable_participant`).
    :param on_url: called with the study page's URL once it is served.
    :return: the evaluation record (also ``evaluation.json``).
    """
    folder, condition = participant.folder, participant.order[0]
    resumed = resume_from is not None
    if resumed:
        consented = any(r.get("event") == "consent" for r in read_journal(participant.journal))
        model = load_checkpoint(resume_from)
    else:
        consented, model = False, build_model(protocol, folder, condition, host)
    teacher = model.teacher
    session = LabellingSession(protocol, participant, condition, resumed=resumed and consented)
    server = LabellingServer(session, host, port)
    try:
        session.label_url = teacher.start()
        session.progress = lambda: {
            "step": int(model.num_timesteps),
            "n_timesteps": protocol.n_timesteps,
            "sessions": int(model.feedback_sessions),
            "labels": int(model.labels_queried),
        }
        on_url(server.start())
        session.wait_labelling()
        steps = protocol.n_timesteps - int(model.num_timesteps)
        session.log({"event": "training_start", "step": int(model.num_timesteps), "steps": steps, "label_run": teacher.run_id})
        checkpoints = TeamCheckpointCallback(model.config.feedback_freq, folder / FOLDER_FILES["checkpoints"])
        model.learn(steps, callback=checkpoints, reset_num_timesteps=not resumed)
        model.save(folder / MODEL_FILE)
        mean, std = model.evaluate_team(n_eval_episodes=protocol.n_eval_episodes)
        evaluation = {
            "participant": participant.id,
            "condition": condition,
            "domain": protocol.domain,
            "n_timesteps": int(model.num_timesteps),
            "sessions": int(model.feedback_sessions),
            "labels_queried": int(model.labels_queried),
            "labelled": int(model.preferences.n_labelled),
            "team_return_mean": mean,
            "team_return_std": std,
            "n_eval_episodes": protocol.n_eval_episodes,
        }
        atomic_write_text(folder / EVALUATION_FILE, json.dumps(evaluation, indent=1) + "\n")
        session.finish({"event": "training_end", **evaluation})
        return evaluation
    finally:
        server.close()
        teacher.close()
