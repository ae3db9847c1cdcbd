"""The study's web server: one participant's session on a token-guarded local page.

The same stack as the labelling page (:class:`~sb3_teampref.localweb.server.LocalServer`):
the standard library's HTTP server on ``127.0.0.1`` by default, one HTML file with vanilla
JavaScript (``static/study.html``) under a content security policy, the participant's token on
every request. What it shares with the labelling study's pages (``static/head.html`` with
``common.css`` and ``common.js``, ``static/done.html``) is inlined into it as it is served
(:func:`~sb3_teampref.localweb.server.page_template`). The API:

- ``GET /api/state``: the current page (the first request enters page 1);
- ``POST /api/next`` ``{"index": i, "consent": true}``: on to the next page;
- ``POST /api/start`` ``{"game": name}``: start the page's game;
- ``POST /api/action`` ``{"game": name, "step": s, "action": a}``: one key press, one step;
- ``GET /api/demo/<i>``: a demo's frames;
- ``POST /api/answers`` ``{"answers": {...}}``: the questionnaire.

Each request that changes anything is journaled (fsynced) before its reply.
"""

from __future__ import annotations

from http import HTTPStatus
from typing import Any

from sb3_teampref.localweb import HttpError, LocalServer, Route, page_template
from sb3_teampref.study.participants import Participant
from sb3_teampref.study.protocol import StudyProtocol
from sb3_teampref.study.session import SessionError, StudySession

__all__ = ["MAX_BODY_BYTES", "StudyServer"]

#: The largest request body: the questionnaire's answers are about 600 bytes.
MAX_BODY_BYTES = 4096


class StudyServer:
    """Serve one participant's study until they reach the end page.

    :param protocol: the study.
    :param participant: the enrolled participant; the page's token is theirs.
    :param host: the address to listen on.
    :param port: the TCP port, 0 for a free one.
    """

    page = staticmethod(page_template("sb3_teampref.study", "static/study.html"))

    def __init__(self, protocol: StudyProtocol, participant: Participant, host: str = "127.0.0.1", port: int = 0) -> None:
        self.session = StudySession(protocol, participant)
        routes = [
            Route("GET", "/api/state", lambda match, body: self.session.state()),
            Route("POST", "/api/next", self._call(self.session.advance)),
            Route("POST", "/api/start", self._call(self.session.start_game)),
            Route("POST", "/api/action", self._call(self.session.act)),
            Route("POST", "/api/answers", self._call(self.session.answer)),
            Route("GET", r"/api/demo/(\d+)", lambda match, body: self._refuse(self.session.demo, int(match.group(1)))),
        ]
        self.server = LocalServer("StudyServer", host, port, participant.token, self.page, routes, MAX_BODY_BYTES)

    @staticmethod
    def _refuse(handler: Any, argument: Any) -> dict[str, Any]:
        try:
            return handler(argument)
        except SessionError as error:
            raise HttpError(HTTPStatus.CONFLICT, str(error)) from None

    def _call(self, handler: Any) -> Any:
        return lambda match, body: self._refuse(handler, body)

    def start(self) -> str:
        """Listen; return the participant's URL (token included)."""
        return self.server.start()

    @property
    def url(self) -> str:
        """The participant's page, token included."""
        return self.server.url

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the participant reaches the end page; ``False`` on ``timeout`` seconds."""
        return self.session.finished.wait(timeout)

    def close(self) -> None:
        """Stop serving and close the journal."""
        self.server.close()
        self.session.close()

    def __enter__(self) -> StudyServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
