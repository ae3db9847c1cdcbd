"""A labelling study participant's pages: consent, instructions, the labelling page's link, the end.

The pages (:data:`LABELLING_PAGES`):

1. ``welcome``: the protocol's information sheet; continuing is consent (journaled as ``consent``);
2. ``instructions``: the protocol's instructions;
3. ``labelling``: the link to the labelling page (:class:`~sb3_teampref.feedback.web.WebTeacher`'s,
   with its own token, shown only from here on) and how training goes on; training starts when
   the participant enters it (:meth:`LabellingSession.wait_labelling`);

then ``done``, entered when training and the evaluation are over (:meth:`LabellingSession.finish`).
The page changes, the consent, the training's start and end are records of the participant's
journal (:class:`~sb3_teampref.localweb.journal.Journal`, the same file and server stack as the
team cooperation study's: :mod:`~sb3_teampref.study.session`, :mod:`~sb3_teampref.study.server`),
fsynced before the page gets its reply. The labels themselves go to the WebTeacher's own journal
in the participant's folder.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from http import HTTPStatus
from typing import Any

from sb3_teampref.localweb import HttpError, Journal, LocalServer, Route, page_template
from sb3_teampref.study.labelling_protocol import LabellingProtocol
from sb3_teampref.study.participants import Participant
from sb3_teampref.study.session import SessionError

__all__ = ["LABELLING_PAGES", "LabellingServer", "LabellingSession"]

#: The page kinds in order.
LABELLING_PAGES = ("welcome", "instructions", "labelling", "done")


class LabellingSession:
    """One participant's pass through a labelling study's pages.

    :param protocol: the study.
    :param participant: the enrolled participant (their journal is written).
    :param condition: their condition.
    :param resumed: the participant consented in an earlier run (its journal says so): start
        on the labelling page.
    """

    def __init__(self, protocol: LabellingProtocol, participant: Participant, condition: str, resumed: bool = False) -> None:
        self.protocol, self.participant, self.condition = protocol, participant, condition
        self.journal = Journal(participant.journal)
        self.index = -1
        self.start_index = LABELLING_PAGES.index("labelling") if resumed else 0
        #: the labelling page's URL (set before the server starts)
        self.label_url = ""
        #: what the labelling page shows of training: a callable returning a small dict
        self.progress: Callable[[], dict[str, Any]] = dict
        self.labelling = threading.Event()
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self.journal.append(
            {
                "event": "resume" if resumed else "session",
                "participant": participant.id,
                "condition": condition,
                "protocol": protocol.name,
                "protocol_sha256": protocol.sha256,
            }
        )

    def close(self) -> None:
        """Close the journal."""
        self.journal.close()

    @property
    def page(self) -> str:
        """The current page (the first before any was entered)."""
        return LABELLING_PAGES[max(self.index, self.start_index)]

    def _enter(self, index: int) -> None:
        self.index = index
        self.journal.append({"event": "page", "index": index, "page": LABELLING_PAGES[index]})
        if LABELLING_PAGES[index] == "labelling":
            self.labelling.set()
        if LABELLING_PAGES[index] == "done":
            self.finished.set()

    def state(self) -> dict[str, Any]:
        """What the page shows now; the first call enters the first page."""
        with self._lock:
            if self.index < 0:
                self._enter(self.start_index)
            return self._view()

    def _view(self) -> dict[str, Any]:
        view: dict[str, Any] = {
            "study": self.protocol.title,
            "participant": self.participant.id,
            "index": self.index,
            "n_pages": len(LABELLING_PAGES),
            "page": self.page,
        }
        if self.page == "welcome":
            view["welcome"] = self.protocol.welcome
        elif self.page == "instructions":
            view["instructions"] = self.protocol.instructions
        elif self.page == "labelling":
            view["label_url"] = self.label_url
            view["training"] = self.progress()
        return view

    def advance(self, body: dict[str, Any]) -> dict[str, Any]:
        """Leave the current page: ``{"index": i}`` (plus ``"consent": true`` on the welcome page).

        A retried request for a page already left returns the state.

        :raises SessionError: for another page's index, a welcome without consent, or the
            labelling page (training ends it).
        """
        index = body.get("index")
        if not isinstance(index, int) or isinstance(index, bool):
            raise SessionError(f'a page change is {{"index": the current page}}, got {body!r}')
        with self._lock:
            if index < self.index:
                return self._view()
            if index != self.index:
                raise SessionError(f"page {index} is not the current page {self.index}")
            if self.page == "welcome":
                if body.get("consent") is not True:
                    raise SessionError('continuing needs the consent box ticked ("consent": true)')
                self.journal.append({"event": "consent", "consent": True})
            elif self.page in ("labelling", "done"):
                raise SessionError("the labelling page ends with training" if self.page == "labelling" else "the study is done")
            self._enter(index + 1)
            return self._view()

    def wait_labelling(self, timeout: float | None = None) -> bool:
        """Block until the participant reaches the labelling page; ``False`` on ``timeout`` seconds."""
        return self.labelling.wait(timeout)

    def log(self, record: dict[str, Any]) -> None:
        """Journal one record of the run (training's start and end, the evaluation)."""
        with self._lock:
            self.journal.append(record)

    def finish(self, record: dict[str, Any]) -> None:
        """Journal the run's end (``record``) and enter the end page."""
        with self._lock:
            self.journal.append(record)
            self._enter(LABELLING_PAGES.index("done"))


class LabellingServer:
    """Serve a labelling study participant's pages (``static/labelling.html``), token-guarded.

    The API: ``GET /api/state``; ``POST /api/next`` ``{"index": i, "consent": true}``.

    :param session: the participant's session.
    :param host: the address to listen on.
    :param port: the TCP port, 0 for a free one.
    """

    page = staticmethod(page_template("sb3_teampref.study", "static/labelling.html"))

    def __init__(self, session: LabellingSession, host: str = "127.0.0.1", port: int = 0) -> None:
        self.session = session
        routes = [
            Route("GET", "/api/state", lambda match, body: self.session.state()),
            Route("POST", "/api/next", lambda match, body: self._next(body)),
        ]
        self.server = LocalServer("LabellingServer", host, port, session.participant.token, self.page, routes, 1024)

    def _next(self, body: dict[str, Any]) -> dict[str, Any]:
        try:
            return self.session.advance(body)
        except SessionError as error:
            raise HttpError(HTTPStatus.CONFLICT, str(error)) from None

    def start(self) -> str:
        """Listen; return the participant's URL (token included)."""
        return self.server.start()

    @property
    def url(self) -> str:
        """The participant's page, token included."""
        return self.server.url

    def close(self) -> None:
        """Stop serving and close the journal."""
        self.server.close()
        self.session.close()
