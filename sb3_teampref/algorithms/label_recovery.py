"""Label recovery after a crash: the labels a resumed model lacks, taken back from where they survived.

``preferences_path`` is written at every session, a checkpoint (``save``) only later, and a
:class:`~sb3_teampref.feedback.web.WebTeacher` journals each answer the moment it is given. So a
run killed between a session and its next checkpoint resumes from a model without its last
sessions' labels. :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint` calls
:func:`recover_labels` (through ``TeamPbrlSAC.recover_labels``) and then
:func:`recover_answers`; both add the labels to the model, count them against its label budget,
move its schedule past their sessions and then run a session's steps 3 and 4 with
:meth:`~sb3_teampref.TeamPbrlSAC.learn_reward`, the method a feedback session runs them with.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sb3_teampref.data.preferences import PreferenceDataset

if TYPE_CHECKING:
    from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC

__all__ = ["recover_answers", "recover_labels", "take_back"]


def recover_labels(model: TeamPbrlSAC, path: str | Path) -> int:
    """Take back the labels a crash left only in the label file, after a resume.

    Adds them to ``model.preferences`` (the file must start with the model's own labels),
    counts them against the label budget (skipped queries, stored with label ``NaN``, included),
    moves the schedule past their sessions, retrains the reward model on every label and
    relabels the buffer. When the first session with a label is among them, pre-training ends
    here and the critic is reset (its ``reset_critic_updates`` are left to SAC's regular
    updates); when every query so far was skipped, pre-training goes on, as after such a
    session. SURF's unlabeled pairs of those sessions are not in the file and stay lost.

    :param model: the resumed model.
    :param path: the label file (``preferences_path``).
    :return: the number of queries recovered, skipped ones included (0 when the file holds
        nothing new).
    :raises ValueError: when the file's first labels are not this model's (another run).
    """
    saved, own = PreferenceDataset.load(path), model.preferences
    n = len(own)
    if len(saved) <= n:
        return 0
    same_start = np.array_equal(saved.labels[:n], own.labels, equal_nan=True) and np.array_equal(
        saved.observations[:n], own.observations
    )
    if saved.margin != own.margin or saved.observations.shape[2:] != own.observations.shape[2:] or not same_start:
        raise ValueError(f"{path}: its first {n} labels are not this model's, so it is the label file of another run")
    return take_back(model, saved, len(np.unique(saved.session[n:])))


def recover_answers(model: TeamPbrlSAC) -> int:
    """Take back the answers a crash left only in the teacher's journal, after a resume.

    A :class:`~sb3_teampref.feedback.web.WebTeacher` journals each answer the moment it is
    given, and writes each session's segments when the session opens, so a run killed
    mid-session (or between a session's end and its label file) leaves answers that neither the
    checkpoint nor the label file holds. :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`
    calls this after :func:`recover_labels`: the journal's finished sessions from
    ``model.feedback_sessions`` on (of this model's own runs; :mod:`sb3_teampref.feedback.recovery`)
    are added to ``model.preferences`` on their own segments, as :func:`recover_labels` adds a
    label file's; the session training died in is kept by the teacher and re-opened when the
    schedule reaches it (:meth:`Teacher.pending_queries`): the same segments, the answers given
    filled in, only the others asked. Its queries count against the budget once it ends, as any
    session's. A scripted teacher keeps no journal: nothing happens.

    :param model: the resumed model.
    :return: the number of queries added now, skipped ones included.
    :raises FileNotFoundError: for a journal session whose segments file is missing, naming it.
    """
    finished = model.teacher.recover_sessions(model.feedback_sessions, model.margin)
    if not finished:
        return 0
    saved = copy.deepcopy(model.preferences)
    for session in finished:
        saved.add(session.queries, session.labels, session=session.session)
    return take_back(model, saved, len(finished))


def take_back(model: TeamPbrlSAC, saved: PreferenceDataset, sessions: int) -> int:
    """Make ``saved`` (the model's labels, then ``sessions`` later sessions') the model's own.

    Counts the new queries against the label budget, moves the schedule past their sessions,
    then (unless every query so far was skipped) retrains the reward model on every label and
    relabels the buffer (:meth:`~sb3_teampref.TeamPbrlSAC.learn_reward`; see :func:`recover_labels`).

    :param model: the resumed model.
    :param saved: its labels, then those of the sessions taken back.
    :param sessions: how many sessions ``saved`` adds.
    :return: the number of queries added, skipped ones included.
    """
    n = len(model.preferences)
    model.preferences = saved
    schedule = model.schedule
    schedule.labels_queried += len(saved) - n
    schedule.sessions += sessions
    if schedule.started:
        schedule.next_step += sessions * model.feedback_freq
    elif saved.n_labelled == 0:  # every query so far was skipped: pre-training goes on
        schedule.next_step = max(schedule.next_step, model.num_timesteps) + sessions * model.feedback_freq
        return len(saved) - n
    else:  # the first session with a label was among them: pre-training is over, the critic is reset
        first = max(model.learning_starts + model.unsupervised_steps, model.num_timesteps)
        schedule.started, schedule.next_step = True, first + sessions * model.feedback_freq
        model.reset_critic()
    model.learn_reward()
    return len(saved) - n
