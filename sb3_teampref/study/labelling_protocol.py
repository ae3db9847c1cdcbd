"""A labelling study's protocol (``kind: labelling``): people label segment pairs while a team trains.

The same file format, checks and errors as the team cooperation study's
(:mod:`~sb3_teampref.study.protocol`), with these keys::

    kind: labelling
    title: Labelling study
    domain: MAHalfCheetah-v0         # a registered team env id
    conditions: [specified, flexible]  # the paper's condition names (envs/conditions.py)
    participants: [P01, P02, P03, P04]
    assignment: counterbalanced      # participant i (as listed) gets conditions[i % len(conditions)];
                                     # or a mapping {P01: specified, ...} naming every participant
    n_timesteps: 20000               # env steps of each participant's run
    seed: 0                          # every participant's run is seeded alike
    hyperparams:                     # TeamPbrlSAC's arguments, the zoo's names and checks
      segment_length: 50             # the label budget and feedback schedule: PbrlConfig's names
      feedback_freq: 5000
      queries_per_session: 10
      max_labels: 40
    repeated_pairs: 4                # optional (0): pairs answered before, asked again later
    session_timeout: null            # optional: seconds a person has per session (WebTeacher's timeout)
    n_eval_episodes: 5               # optional: episodes of the trained team's evaluation
    welcome: |                       # the information sheet; continuing is consent
      ...
    instructions: |                  # shown before the labelling page
      ...

The ``hyperparams`` are checked as the zoo's hyperparameter files are
(:func:`~sb3_teampref.zoo.config.check_entry`: known names, YAML types, then
:class:`~sb3_teampref.algorithms.pbrl_config.PbrlConfig`'s rules on the domain's family), so a
protocol is refused exactly when the model would refuse it; the keys the study sets itself
(the teacher, the seed, the condition's human side, the label file) are refused there.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_teampref.algorithms.pbrl_config import PbrlConfig
from sb3_teampref.common.validation import choices_hint, did_you_mean
from sb3_teampref.envs.conditions import CONDITIONS
from sb3_teampref.envs.registry import DOMAINS
from sb3_teampref.study.participants import ID_PATTERN, ParticipantError
from sb3_teampref.study.protocol import ProtocolError, _Checker
from sb3_teampref.zoo.config import ZOO_KEYS, ZooConfigError, check_entry

__all__ = ["ASSIGNMENTS", "STUDY_OWNED", "LabellingProtocol", "check_labelling_protocol"]

#: ``counterbalanced``: the participants, as listed, take the conditions in turn.
ASSIGNMENTS = ("counterbalanced",)
#: TeamPbrlSAC arguments the study sets itself, so refused in ``hyperparams``.
STUDY_OWNED = (
    "teacher",
    "teacher_kwargs",
    "seed",
    "preferences_path",
    "human_policies",
    "access_budget",
    "human_after_budget",
    "env",
    "verbose",
    "device",
    "tensorboard_log",
)
_KEYS = {
    "kind",
    "title",
    "domain",
    "conditions",
    "participants",
    "assignment",
    "n_timesteps",
    "seed",
    "hyperparams",
    "repeated_pairs",
    "session_timeout",
    "n_eval_episodes",
    "welcome",
    "instructions",
}
_OPTIONAL = {"kind", "assignment", "seed", "hyperparams", "repeated_pairs", "session_timeout", "n_eval_episodes"}


@dataclass(frozen=True)
class LabellingProtocol:
    """A checked labelling protocol (see the module docstring for the keys).

    :param name: the study's name: the file stem, and its folder under the study root.
    :param title: the pages' title.
    :param domain: the team env id.
    :param conditions: the condition names.
    :param participants: the participant ids, as listed.
    :param assignment: each participant's condition.
    :param n_timesteps: env steps of a participant's run.
    :param seed: the runs' seed.
    :param hyperparams: TeamPbrlSAC's arguments (checked).
    :param config: the preference-learning settings they resolve to on the domain's family.
    :param repeated_pairs: answered pairs asked again later, for the consistency check.
    :param session_timeout: seconds per session, ``None``: wait.
    :param n_eval_episodes: episodes of the trained team's evaluation.
    :param welcome: the information sheet.
    :param instructions: the text before the labelling page.
    :param source: the protocol's YAML text, kept with each participant.
    """

    name: str
    title: str
    domain: str
    conditions: tuple[str, ...]
    participants: tuple[str, ...]
    assignment: Mapping[str, str]
    n_timesteps: int
    seed: int
    hyperparams: Mapping[str, Any]
    config: PbrlConfig
    repeated_pairs: int
    session_timeout: float | None
    n_eval_episodes: int
    welcome: str
    instructions: str
    source: str

    kind = "labelling"

    @property
    def sha256(self) -> str:
        """The hash of :attr:`source`, recorded with each participant."""
        return hashlib.sha256(self.source.encode()).hexdigest()

    @property
    def family(self) -> str:
        """The domain's family (``"mujoco"`` or ``"highway"``)."""
        return DOMAINS[self.domain].family

    def condition_of(self, participant_id: str) -> str:
        """The condition the assignment gives ``participant_id``.

        :raises ParticipantError: for a bad id, or one the protocol does not list, naming it.
        """
        if not (isinstance(participant_id, str) and ID_PATTERN.fullmatch(participant_id)):
            raise ParticipantError(
                f"a participant id is letters, digits, '-' and '_' (at most 32, a letter or digit first), got {participant_id!r}"
            )
        if participant_id not in self.assignment:
            raise ParticipantError(
                f"participant {participant_id!r} is not one of study {self.name!r}'s participants "
                f"{list(self.participants)}{did_you_mean(participant_id, self.participants)}"
            )
        return self.assignment[participant_id]

    def order_of(self, participant_id: str, index: int) -> tuple[str, ...]:
        """What :func:`~sb3_teampref.study.participants.enroll` records as the participant's order: their condition."""
        return (self.condition_of(participant_id),)

    def env_kwargs(self, condition: str) -> dict[str, Any]:
        """The human side of ``condition`` on the domain (TeamPbrlSAC's arguments of those names)."""
        return dict(CONDITIONS[condition][self.family])


def _participants(c: _Checker, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise c.fail("participants", f"must be a non-empty list of participant ids, got {value!r}")
    ids: list[str] = []
    for i, pid in enumerate(value):
        if not (isinstance(pid, str) and ID_PATTERN.fullmatch(pid)):
            raise c.fail(
                f"participants[{i}]", f"must be letters, digits, '-' and '_' (at most 32, a letter or digit first), got {pid!r}"
            )
        if pid in ids:
            raise c.fail(f"participants[{i}]", f"{pid!r} is listed twice")
        ids.append(pid)
    return tuple(ids)


def _assignment(c: _Checker, value: Any, participants: tuple[str, ...], conditions: tuple[str, ...]) -> dict[str, str]:
    if isinstance(value, str):
        c.choice(value, "assignment", list(ASSIGNMENTS))
        return {pid: conditions[i % len(conditions)] for i, pid in enumerate(participants)}
    if not isinstance(value, Mapping):
        raise c.fail("assignment", f"must be 'counterbalanced' or a mapping of participant -> condition, got {value!r}")
    for pid, condition in value.items():
        if pid not in participants:
            raise c.fail("assignment", f"names an unknown participant {pid!r}{choices_hint(pid, participants)}")
        c.choice(condition, f"assignment.{pid}", list(conditions))
    for pid in participants:
        if pid not in value:
            raise c.fail("assignment", f"gives no condition to participant {pid!r}")
    return dict(value)


def check_labelling_protocol(path: Path, source: str, data: Mapping[str, Any]) -> LabellingProtocol:
    """Check a labelling protocol's mapping (``load_protocol`` reads the file and calls it).

    :param path: the file, for messages; its stem is the study's name.
    :param source: its text.
    :param data: its YAML mapping.
    :raises ProtocolError: naming the file, the key and the bad value.
    """
    c = _Checker(str(path))
    data = c.mapping(data, "the protocol", _KEYS, _KEYS - _OPTIONAL)
    domain = data["domain"]
    if domain not in DOMAINS:
        raise c.fail("domain", f"must be a registered team env id, got {domain!r}{choices_hint(domain, DOMAINS)}")
    family = DOMAINS[domain].family
    raw_conditions = data["conditions"]
    if not isinstance(raw_conditions, list) or not raw_conditions:
        raise c.fail("conditions", f"must be a non-empty list of condition names, got {raw_conditions!r}")
    conditions: list[str] = []
    for i, name in enumerate(raw_conditions):
        c.choice(name, f"conditions[{i}]", sorted(CONDITIONS))
        if name in conditions:
            raise c.fail(f"conditions[{i}]", f"{name!r} is listed twice")
        conditions.append(name)
    participants = _participants(c, data["participants"])
    assignment = _assignment(c, data.get("assignment", "counterbalanced"), participants, tuple(conditions))
    hyperparams = data.get("hyperparams") or {}
    if not isinstance(hyperparams, Mapping):
        raise c.fail("hyperparams", f"must be a mapping of TeamPbrlSAC arguments, got {hyperparams!r}")
    for key in hyperparams:
        if key in STUDY_OWNED:
            raise c.fail("hyperparams", f"may not set {key!r}: the study sets it (the teacher, the seed, the condition)")
        if key in ZOO_KEYS:
            raise c.fail("hyperparams", f"may not set {key!r}: it is the zoo's, not a TeamPbrlSAC argument")
    try:
        check_entry(domain, dict(hyperparams))
    except ZooConfigError as error:
        raise c.fail("hyperparams", f"is bad: {error}") from None
    config = PbrlConfig.from_arguments(hyperparams, family)
    n_timesteps = c.integer(data["n_timesteps"], "n_timesteps", 1)
    learning_starts = hyperparams.get("learning_starts", 1000)
    first_session = learning_starts + config.unsupervised_steps
    if n_timesteps < first_session:
        raise ProtocolError(
            f"{path}: n_timesteps={n_timesteps} ends before the first feedback session at step {first_session} (learning_starts="
            f"{learning_starts} + unsupervised_steps={config.unsupervised_steps}): nobody would label anything",
        )
    repeated = c.integer(data.get("repeated_pairs", 0), "repeated_pairs", 0)
    before_last = config.max_labels - config.queries_per_session
    if repeated > before_last:
        raise ProtocolError(
            f"{path}: repeated_pairs={repeated} is more than the {before_last} pairs answered before the last "
            f"session (max_labels={config.max_labels} - queries_per_session={config.queries_per_session}): the repeats "
            "are pairs of earlier sessions asked again in later ones",
        )
    timeout = data.get("session_timeout")
    return LabellingProtocol(
        name=path.stem,
        title=c.text(data["title"], "title"),
        domain=domain,
        conditions=tuple(conditions),
        participants=participants,
        assignment=assignment,
        n_timesteps=n_timesteps,
        seed=c.integer(data.get("seed", 0), "seed", 0),
        hyperparams=dict(hyperparams),
        config=config,
        repeated_pairs=repeated,
        session_timeout=None if timeout is None else c.seconds(timeout, "session_timeout"),
        n_eval_episodes=c.integer(data.get("n_eval_episodes", 5), "n_eval_episodes", 1),
        welcome=c.text(data["welcome"], "welcome"),
        instructions=c.text(data["instructions"], "instructions"),
        source=source,
    )
