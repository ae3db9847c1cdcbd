"""A token-guarded HTTP server on this machine for a one-page app: the labelling page, the study.

:class:`LocalServer` is the standard library's threading HTTP server with what both pages need
and nothing else:

- every request must carry the app's random token (``?token=`` or an ``X-Token`` header) or
  gets 403, compared in constant time;
- ``GET /`` serves the app's one HTML file (with the files it includes inlined:
  :func:`page_template`) with a content security policy that lets it run only its own inline
  script and style (a fresh nonce per load) and load nothing but its own images and API: no
  other origin, no form posts, no framing;
- the app's API is a list of :class:`Route`: a method and a path pattern, answered with JSON
  (or :class:`RawReply` bytes); a known path asked with another method gets 405, anything
  else 404;
- request bodies are JSON objects of at most ``max_body`` bytes (413 above, 415 for another
  content type, 400 for bad JSON);
- it binds ``127.0.0.1`` unless another host is given, and serves from a daemon thread.
"""

from __future__ import annotations

import hmac
import json
import posixpath
import re
import secrets
import socket
import threading
import urllib.parse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

__all__ = [
    "INCLUDE_PATTERN",
    "MAX_BODY_BYTES",
    "TOKEN_PATTERN",
    "HttpError",
    "LocalServer",
    "RawReply",
    "Route",
    "check_host_port",
    "check_token",
    "content_security_policy",
    "page_template",
]

#: Largest request body a server reads by default (a label is about 50 bytes).
MAX_BODY_BYTES = 1024
#: A token: at least 16 URL-safe characters.
TOKEN_PATTERN = re.compile(r"[A-Za-z0-9_-]{16,}")
#: A page's mark for a file it includes (:func:`page_template`): ``__INCLUDE(common.css)__``.
INCLUDE_PATTERN = re.compile(r"__INCLUDE\(([\w-]+\.(?:css|js|html))\)__")


class HttpError(Exception):
    """An error reply: its status and a message for the page (``{"error": message}``).

    :param status: the HTTP status.
    :param message: what was wrong, naming the bad value.
    """

    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status, self.message = status, message


@dataclass(frozen=True)
class RawReply:
    """A reply that is not JSON (e.g. a JPEG).

    :param body: the bytes.
    :param content_type: their MIME type.
    :param headers: more headers (``Cache-Control`` replaces the default ``no-store``).
    """

    body: bytes
    content_type: str
    headers: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Route:
    """One API endpoint.

    :param method: ``"GET"`` or ``"POST"``.
    :param path: a regular expression the whole path must match, e.g. ``r"/api/state"``.
    :param handler: called with the path's match and, for a POST, the JSON body (a dict;
        ``None`` for a GET); returns a JSON object or a :class:`RawReply`, or raises
        :class:`HttpError`.
    """

    method: str
    path: str
    handler: Callable[[re.Match[str], dict[str, Any] | None], dict[str, Any] | RawReply]


def check_host_port(host: Any, port: Any) -> None:
    """Refuse a bad address before anything listens.

    :param host: a non-empty address, e.g. ``"127.0.0.1"``.
    :param port: an integer in ``[0, 65535]`` (0: a free port).
    :raises ValueError: naming the bad value.
    """
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be a non-empty address such as '127.0.0.1', got {host!r}")
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer in [0, 65535] (0: a free port), got {port!r}")


def check_token(token: Any) -> None:
    """Refuse a token that is not at least 16 URL-safe characters.

    :param token: the secret.
    :raises ValueError: saying how long it was (not the token itself).
    """
    if not (isinstance(token, str) and TOKEN_PATTERN.fullmatch(token)):
        what = f"a {len(token)}-character string" if isinstance(token, str) else repr(token)
        raise ValueError(f"token must be at least 16 URL-safe characters (letters, digits, '-', '_'), got {what}")


def content_security_policy(nonce: str) -> str:
    """The page's policy: its own nonce'd script and style, its own images and API, nothing else."""
    return (
        f"default-src 'none'; script-src 'nonce-{nonce}'; style-src 'nonce-{nonce}'; img-src 'self'; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    )


def page_template(package: str, name: str) -> Callable[[str], bytes]:
    """A page from the package's files, its ``__INCLUDE(file)__`` marks replaced by the text of
    ``file`` (a file beside the page that pages share, itself with marks of its own: a head, a
    style, a script; inlined, so that the page is one reply under its content security policy)
    and its ``__NONCE__`` marks filled per load.

    :param package: the package holding the file, e.g. ``"sb3_teampref.feedback"``.
    :param name: its path in the package, e.g. ``"static/label.html"``.
    :return: ``page(nonce) -> bytes``; the file (and what it includes) is read on the first call.
    :raises ValueError: on that call, for a file that includes itself, naming it.
    """
    folder = resources.files(package).joinpath(posixpath.dirname(name))
    text: list[str] = []

    def inlined(template: str, within: tuple[str, ...]) -> str:
        def include(mark: re.Match[str]) -> str:
            if mark[1] in within:
                raise ValueError(f"{package}:{name} includes {mark[1]!r} within itself ({' < '.join(within)})")
            return inlined(folder.joinpath(mark[1]).read_text("utf-8").removesuffix("\n"), (*within, mark[1]))

        return INCLUDE_PATTERN.sub(include, template)

    def page(nonce: str) -> bytes:
        if not text:
            page_name = posixpath.basename(name)
            text.append(inlined(folder.joinpath(page_name).read_text("utf-8"), (page_name,)))
        return text[0].replace("__NONCE__", nonce).encode()

    return page


class _HTTPServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address: tuple[str, int], app: LocalServer) -> None:
        self.address_family = socket.AF_INET6 if ":" in address[0] else socket.AF_INET
        self.app = app
        super().__init__(address, _Handler)


class _Handler(BaseHTTPRequestHandler):
    server: _HTTPServer
    server_version = "sb3-teampref-web"
    sys_version = ""
    timeout = 30  # seconds a client may take to send its request

    def log_message(self, format: str, *args: Any) -> None:
        return None  # pages poll: no log line per request

    def do_GET(self) -> None:
        self._dispatch()

    def do_POST(self) -> None:
        self._dispatch()

    do_HEAD = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = do_GET

    def _dispatch(self) -> None:
        app = self.server.app
        url = urllib.parse.urlsplit(self.path)
        given = urllib.parse.parse_qs(url.query).get("token", [])
        token = self.headers.get("X-Token") or (given[0] if len(given) == 1 else "")
        if not hmac.compare_digest(token.encode(), app.token.encode()):
            self._send(HTTPStatus.FORBIDDEN, b"403 Forbidden: this page needs the token of its URL\n", "text/plain")
            return
        try:
            if self.command == "GET" and url.path == "/":
                nonce = secrets.token_urlsafe(16)
                headers = {"Content-Security-Policy": content_security_policy(nonce)}
                self._send(HTTPStatus.OK, app.page(nonce), "text/html; charset=utf-8", headers)
                return
            known = url.path == "/"
            for route in app.routes:
                match = re.fullmatch(route.path, url.path)
                if match is None:
                    continue
                known = True
                if route.method == self.command:
                    reply = route.handler(match, self._read_json(app.max_body) if self.command == "POST" else None)
                    if isinstance(reply, RawReply):
                        self._send(HTTPStatus.OK, reply.body, reply.content_type, reply.headers)
                    else:
                        self._send_json(HTTPStatus.OK, reply)
                    return
            if known:
                raise HttpError(HTTPStatus.METHOD_NOT_ALLOWED, f"{self.command} is not allowed on {url.path}")
            raise HttpError(HTTPStatus.NOT_FOUND, f"nothing is served at {url.path}")
        except HttpError as error:
            self._send_json(error.status, {"error": error.message})

    def _read_json(self, max_body: int) -> dict[str, Any]:
        length = self.headers.get("Content-Length")
        if length is None:
            raise HttpError(HTTPStatus.LENGTH_REQUIRED, "a request with a body needs a Content-Length")
        if not length.isdigit():
            raise HttpError(HTTPStatus.BAD_REQUEST, f"bad Content-Length {length!r}")
        if int(length) > max_body:
            self.close_connection = True  # the body is not read
            raise HttpError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"a request body may hold at most {max_body} bytes")
        if not (self.headers.get("Content-Type") or "").startswith("application/json"):
            self.close_connection = True
            raise HttpError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "a request body is JSON (Content-Type: application/json)")
        try:
            body = json.loads(self.rfile.read(int(length)))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise HttpError(HTTPStatus.BAD_REQUEST, "the request body is not JSON") from None
        if not isinstance(body, dict):
            raise HttpError(HTTPStatus.BAD_REQUEST, "the request body is a JSON object")
        return body

    def _send_json(self, status: HTTPStatus, payload: dict[str, Any]) -> None:
        self._send(status, json.dumps(payload, allow_nan=False).encode(), "application/json")

    def _send(self, status: HTTPStatus, body: bytes, content_type: str, headers: dict[str, str] | None = None) -> None:
        self.send_response(status)
        extra = {"Cache-Control": "no-store", **(headers or {})}
        for key, value in {
            "Content-Type": content_type,
            "Content-Length": str(len(body)),
            "X-Content-Type-Options": "nosniff",
            "Referrer-Policy": "no-referrer",
            "X-Frame-Options": "DENY",
            **extra,
        }.items():
            self.send_header(key, value)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)


class LocalServer:
    """A one-page app's server: its token, its page, its routes; started by :meth:`start`.

    :param name: who serves, for messages (``"WebTeacher"``).
    :param host: the address to listen on; ``127.0.0.1`` keeps the page on this machine.
    :param port: the TCP port, 0 for a free one.
    :param token: the secret every request must carry (see :func:`check_token`).
    :param page: ``page(nonce) -> bytes``, the HTML served at ``/`` (:func:`page_template`).
    :param routes: the API.
    :param max_body: the largest request body read, in bytes.
    """

    def __init__(
        self,
        name: str,
        host: str,
        port: int,
        token: str,
        page: Callable[[str], bytes],
        routes: Sequence[Route],
        max_body: int = MAX_BODY_BYTES,
    ) -> None:
        check_host_port(host, port)
        check_token(token)
        self.name, self.host, self.requested_port, self.token = name, host, port, token
        self.page, self.routes, self.max_body = page, tuple(routes), max_body
        self.port: int | None = None
        self._server: _HTTPServer | None = None
        self._thread: threading.Thread | None = None

    def start(self) -> str:
        """Listen and serve from a daemon thread (once); return :attr:`url`.

        :raises OSError: when the address cannot be bound, naming it.
        """
        if self._server is None:
            try:
                server = _HTTPServer((self.host, self.requested_port), self)
            except OSError as error:
                raise OSError(f"{self.name} cannot listen on {self.host}:{self.requested_port}: {error}") from error
            self._server, self.port = server, int(server.server_address[1])
            self._thread = threading.Thread(target=server.serve_forever, name=f"{self.name}:{self.port}", daemon=True)
            self._thread.start()
        return self.url

    @property
    def running(self) -> bool:
        """Whether it serves now."""
        return self._server is not None

    @property
    def url(self) -> str:
        """The page, token included: ``http://127.0.0.1:PORT/?token=...`` (after :meth:`start`)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/?token={self.token}"

    def close(self) -> None:
        """Stop serving; :meth:`start` listens again (on the requested port)."""
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            if self._thread is not None:
                self._thread.join(timeout=5)
        self._server = self._thread = None
