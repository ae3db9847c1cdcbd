"""A participant's session: the six pages in the appendix's order, journaled as they happen.

The pages (:data:`PAGES`), as the appendix "User Study Details" describes them:

1. ``welcome``: the information sheet; continuing is consent (journaled as ``consent``);
2. ``instructions``: the task, the controls and the legend;
3. ``demos``: replays of joint policies that succeed;
4. ``practice``: a game to try the controls;
5. ``treatment``: the two treatments, one page each, in the participant's order, each with
   its instructions first and then the game;
6. ``questionnaire``: the appendix's items;

then ``done``. Every page entry, the consent, every game start, action and end, every demo
replay and the answers are records of the participant's journal
(:class:`~sb3_teampref.localweb.journal.Journal`), written and fsynced before the page gets
its reply. A record's ``time`` is the server's clock when it was taken; a time limit's
``game_end`` carries the deadline's time itself.
"""

from __future__ import annotations

import threading
from datetime import datetime, timezone
from typing import Any

from sb3_teampref.localweb import Journal
from sb3_teampref.study.demos import record_demo
from sb3_teampref.study.game import Game, GameError
from sb3_teampref.study.participants import Participant
from sb3_teampref.study.protocol import StudyProtocol
from sb3_teampref.study.questionnaire import check_answers

__all__ = ["PAGES", "SessionError", "StudySession"]

#: The page kinds in order (``treatment`` twice); the appendix's six pages and the end.
PAGES = ("welcome", "instructions", "demos", "practice", "treatment", "questionnaire", "done")


class SessionError(ValueError):
    """A request the session refuses now; the message says why."""


def _iso(seconds: float) -> str:
    return datetime.fromtimestamp(seconds, timezone.utc).isoformat(timespec="milliseconds")


class StudySession:
    """One participant's pass through the study.

    :param protocol: the study.
    :param participant: the enrolled participant (their journal is written).
    """

    def __init__(self, protocol: StudyProtocol, participant: Participant) -> None:
        self.protocol, self.participant = protocol, participant
        self.journal = Journal(participant.journal)
        self.pages: list[dict[str, Any]] = [{"page": p} for p in PAGES[:4]]
        cases = {t.name: i + 1 for i, t in enumerate(protocol.treatments)}  # the questionnaire's Case 1 and 2
        self.pages += [
            {"page": "treatment", "treatment": name, "case": cases[name], "round": i + 1}
            for i, name in enumerate(participant.order)
        ]
        self.pages += [{"page": "questionnaire"}, {"page": "done"}]
        practice = protocol.practice
        instructions = "Try the controls: move around, pick things up and put them down. End the practice when you are ready."
        self.games = {
            "practice": Game(
                "practice", "Practice", protocol.layout, practice.helper, None, practice.seed, practice.time_limit,
                protocol.max_steps, instructions,
            )
        }  # fmt: skip
        for t in protocol.treatments:
            self.games[t.name] = Game(
                t.name,
                t.title,
                protocol.layout,
                t.helper,
                t.plan,
                t.seed,
                protocol.time_limit,
                protocol.max_steps,
                t.instructions,
            )
        self.demos = [record_demo(protocol, demo) for demo in protocol.demos]
        self.index = -1  # no page entered yet
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self._log(
            {
                "event": "session",
                "participant": participant.id,
                "order": list(participant.order),
                "protocol": protocol.name,
                "protocol_sha256": protocol.sha256,
            }
        )

    def _log(self, record: dict[str, Any]) -> dict[str, Any]:
        return self.journal.append(record)

    def close(self) -> None:
        """Close the journal."""
        self.journal.close()

    # ------------------------------------------------------------------ pages
    @property
    def page(self) -> dict[str, Any]:
        """The current page (the first before any was entered)."""
        return self.pages[max(self.index, 0)]

    def _game(self) -> Game | None:
        page = self.page
        name = "practice" if page["page"] == "practice" else page.get("treatment")
        return None if name is None else self.games[name]

    def _enter(self, index: int) -> None:
        self.index = index
        page = self.pages[index]
        self._log({"event": "page", "index": index, **page})
        if page["page"] == "done":
            self.finished.set()

    def _expire(self) -> None:
        game = self._game()
        if game is not None and game.expired():
            self._log({**game.end("time_limit"), "time": _iso(game.deadline)})

    def state(self) -> dict[str, Any]:
        """What the page shows now; the first call enters page 1."""
        with self._lock:
            if self.index < 0:
                self._enter(0)
            self._expire()
            return self._view()

    def _view(self) -> dict[str, Any]:
        page = self.page
        view: dict[str, Any] = {
            "study": self.protocol.title,
            "participant": self.participant.id,
            "index": self.index,
            "n_pages": len(self.pages),
            "page": page["page"],
            "case": page.get("case"),
            "round": page.get("round"),
        }
        if page["page"] == "welcome":
            view["welcome"] = self.protocol.welcome
        elif page["page"] in ("instructions", "practice", "treatment"):
            view["legend"] = self.games["practice"].env.state()["legend"]
        if page["page"] == "demos":
            view["demos"] = [
                {"title": d.title, "steps": len(f) - 1} for d, f in zip(self.protocol.demos, self.demos, strict=True)
            ]
        game = self._game()
        if game is not None:
            view["game"] = game.view()
        if page["page"] == "questionnaire":
            view["questions"] = [q.as_dict() for q in self.protocol.questionnaire]
            view["treatments"] = [{"name": t.name, "title": t.title} for t in self.protocol.treatments]
        return view

    def advance(self, body: dict[str, Any]) -> dict[str, Any]:
        """Leave the current page for the next: ``{"index": i}`` (plus ``"consent": true`` on page 1).

        A retried request for a page already left returns the state.

        :raises SessionError: for another page's index, a welcome without consent, a treatment
            not played to its end, or the questionnaire (its answers advance it).
        """
        index = body.get("index")
        if not isinstance(index, int) or isinstance(index, bool):
            raise SessionError(f'a page change is {{"index": the current page}}, got {body!r}')
        with self._lock:
            self._expire()
            if index < self.index:
                return self._view()
            if index != self.index:
                raise SessionError(f"page {index} is not the current page {self.index}")
            page, game = self.page["page"], self._game()
            if page == "welcome":
                if body.get("consent") is not True:
                    raise SessionError('continuing needs the consent box ticked ("consent": true)')
                self._log({"event": "consent", "consent": True})
            elif page == "practice" and game.status == "play":
                self._log(game.end("ended"))
            elif page == "treatment" and game.status != "over":
                raise SessionError(f"the game {game.name!r} is not over yet")
            elif page in ("questionnaire", "done"):
                raise SessionError("the questionnaire is left by sending its answers" if page != "done" else "the study is done")
            self._enter(index + 1)
            return self._view()

    def start_game(self, body: dict[str, Any]) -> dict[str, Any]:
        """Start the current page's game: ``{"game": name}``."""
        with self._lock:
            game = self._game()
            if game is None or body.get("game") != game.name:
                raise SessionError(f"game {body.get('game')!r} is not on the current page")
            if game.start():
                self._log({"event": "game_start", "game": game.name, "helper": game.helper, "plan": game.plan, "seed": game.seed})
            return self._view()

    def act(self, body: dict[str, Any]) -> dict[str, Any]:
        """The person's action: ``{"game": name, "step": s, "action": a}``; the helper answers."""
        with self._lock:
            self._expire()
            game = self._game()
            if game is None or body.get("game") != game.name:
                raise SessionError(f"game {body.get('game')!r} is not on the current page")
            try:
                record = game.act(body.get("step"), body.get("action"))
            except GameError as error:
                raise SessionError(str(error)) from None
            if record is not None:
                self._log(record)
                if record["delivered"]:
                    self._log(game.end("delivered"))
                elif game.env.steps >= game.max_steps:
                    self._log(game.end("step_limit"))
            return self._view()

    def demo(self, index: int) -> dict[str, Any]:
        """Demo ``index``'s frames (journaled as a ``demo`` replay)."""
        with self._lock:
            if self.page["page"] != "demos" or not 0 <= index < len(self.demos):
                raise SessionError(f"no demo {index} on the current page")
            self._log({"event": "demo", "demo": index, "title": self.protocol.demos[index].title})
            return {"title": self.protocol.demos[index].title, "frames": self.demos[index]}

    def answer(self, body: dict[str, Any]) -> dict[str, Any]:
        """The questionnaire's answers: ``{"answers": {question id: integer}}``; then the end page."""
        with self._lock:
            if self.page["page"] != "questionnaire":
                raise SessionError("the questionnaire is not the current page")
            try:
                answers = check_answers(self.protocol.questionnaire, body.get("answers"))
            except ValueError as error:
                raise SessionError(str(error)) from None
            self._log({"event": "answers", "answers": answers})
            self._enter(self.index + 1)
            return self._view()
