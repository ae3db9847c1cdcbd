"""Simulated participants: a scripted person plays a study through its real server, over HTTP.

For a dry run of a protocol before real people take it, and for the shipped example
(``notebooks/data/team_cooperation_example/``) that the notebook
``notebooks/team_cooperation_study.ipynb`` reports on. A :class:`SimulatedParticipant` sends
what the page sends (consent, page changes, a game's start, one action per step, the
questionnaire's answers) to a :class:`~sb3_teampref.study.server.StudyServer`, waiting its
think time before each action, so that its journal is a real participant's in form and in
timing. It is not a person: the example's numbers say nothing about people.

A participant who ``follows_plan`` takes the highlighted action when there is one (the rigid
case) and otherwise acts as :class:`~sb3_teampref.envs.kitchen.ReactivePerson` ``(adapt=True)``;
one who does not acts as ``ReactivePerson(adapt=False)`` throughout, highlight or not.
"""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from sb3_teampref.envs.kitchen import ReactivePerson, TeamKitchenEnv
from sb3_teampref.study.participants import Participant, enroll
from sb3_teampref.study.protocol import StudyProtocol
from sb3_teampref.study.server import StudyServer

__all__ = ["SimulatedParticipant", "simulate_study"]


@dataclass
class SimulatedParticipant:
    """A scripted participant.

    :param id: their participant id.
    :param follows_plan: take the highlighted action when there is one.
    :param think: seconds before each action, or ``think(game, step) -> seconds``.
    :param answers: the questionnaire's answers by question id (every item).
    :param reading: seconds on each page before going on (instructions, demos, briefs).
    """

    id: str
    follows_plan: bool
    think: float | Callable[[str, int], float]
    answers: Mapping[str, int]
    reading: float = 0.0
    log: list[dict[str, Any]] = field(default_factory=list)

    def _pause(self, game: str, step: int) -> None:
        seconds = self.think(game, step) if callable(self.think) else self.think
        time.sleep(max(0.0, float(seconds)))

    def run(self, protocol: StudyProtocol, participant: Participant, max_actions: int = 1000) -> None:
        """Play the whole study on a fresh server for ``participant`` (enrolled as :attr:`id`).

        :param protocol: the study.
        :param participant: their enrolment.
        :param max_actions: a bound on the actions per game, against a person who never ends it.
        :raises RuntimeError: when the server refuses a request, with its message.
        """
        with StudyServer(protocol, participant) as server:
            base = server.url.split("/?")[0]

            def call(method: str, path: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
                data = None if body is None else json.dumps(body).encode()
                headers = {"X-Token": participant.token, "Content-Type": "application/json"}
                request = urllib.request.Request(base + path, data=data, method=method, headers=headers)
                try:
                    with urllib.request.urlopen(request, timeout=30) as reply:
                        return json.loads(reply.read())
                except urllib.error.HTTPError as error:
                    raise RuntimeError(f"{participant.id}: {method} {path}: {error.read().decode()}") from None

            state = call("GET", "/api/state")
            while state["page"] != "done":
                page = state["page"]
                time.sleep(self.reading)
                if page == "welcome":
                    state = call("POST", "/api/next", {"index": state["index"], "consent": True})
                elif page == "demos":
                    for i in range(len(state["demos"])):
                        call("GET", f"/api/demo/{i}")
                    state = call("POST", "/api/next", {"index": state["index"]})
                elif page == "practice":
                    state = call("POST", "/api/next", {"index": state["index"]})  # skips the practice
                elif page == "treatment":
                    state = self._play(protocol, state, call, max_actions)
                    state = call("POST", "/api/next", {"index": state["index"]})
                elif page == "questionnaire":
                    state = call("POST", "/api/answers", {"answers": dict(self.answers)})
                else:
                    state = call("POST", "/api/next", {"index": state["index"]})

    def _play(self, protocol: StudyProtocol, state: dict[str, Any], call: Callable[..., dict[str, Any]], max_actions: int):
        name = state["game"]["name"]
        treatment = protocol.treatment(name)
        mirror = TeamKitchenEnv(protocol.layout, helper=treatment.helper)  # the server's game, step for step
        mirror.reset(seed=treatment.seed)
        person = ReactivePerson(adapt=self.follows_plan)
        state = call("POST", "/api/start", {"game": name})
        for _ in range(max_actions):
            game = state["game"]
            if game["status"] != "play":
                break
            suggested = game["suggested"]
            action = suggested if self.follows_plan and suggested is not None else person.act(mirror)
            self._pause(name, game["kitchen"]["step"])
            state = call("POST", "/api/action", {"game": name, "step": game["kitchen"]["step"], "action": action})
            mirror.step(action)
            self.log.append({"game": name, "step": game["kitchen"]["step"], "suggested": suggested, "action": action})
        if state["game"]["status"] == "play":
            raise RuntimeError(f"{self.id}: game {name!r} not over after {max_actions} actions")
        return state


def simulate_study(
    protocol: StudyProtocol, people: list[SimulatedParticipant], root: str | os.PathLike, parallel: bool = True
) -> list[Participant]:
    """Enrol ``people`` in order (so the counterbalanced orders alternate) and run them.

    :param protocol: the study.
    :param people: the simulated participants.
    :param root: the folder of the studies' folders.
    :param parallel: run them at the same time, each on its own server (their clocks are real).
    :return: their enrolments.
    """
    import threading

    participants = [enroll(protocol, person.id, root) for person in people]
    errors: list[BaseException] = []

    def one(person: SimulatedParticipant, participant: Participant) -> None:
        try:
            person.run(protocol, participant)
        except BaseException as error:  # re-raised below
            errors.append(error)

    threads = [threading.Thread(target=one, args=pair) for pair in zip(people, participants, strict=True)]
    for thread in threads:
        thread.start()
        if not parallel:
            thread.join()
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]
    return participants
