"""``WebTeacher``: a person labels the queried segment pairs in a browser, while the team trains.

At every feedback session :meth:`WebTeacher.label` draws the session's segments again from the
physics (or traffic) state stored with them (:mod:`sb3_teampref.envs.replay`), serves them on a
local web page and returns the person's answers once every query is answered, or once
``timeout`` seconds have passed since the last query was drawn (the unanswered ones are then
skipped, ``NaN``). Training waits meanwhile, as it waits for any teacher.

The page (``static/label.html``: one HTML file with vanilla JavaScript, nothing fetched from
elsewhere) shows one query at a time, the two segments side by side as looping animations
played in step, the first on the left, with the buttons **Left**, **Right**, **Equal** and
**Skip** (keys 1, 2, 3, 0: labels 0, 1, 0.5 and NaN), "Query i of n" and the session number,
and the env's task in one sentence. The frames paint the human's part orange and the AI
agent's purple (:mod:`sb3_teampref.envs.team_colors`), and a legend under the task says so,
naming the parts each moves (``/api/state``'s ``team``). Replay controls under the segments
pause and play them, step them one frame back or forward, and play them at 0.25x, 0.5x or
1x their real speed; a running timer shows the time spent on the current query since the
page showed it.

Durable answers: each answer is appended, with its run, session, query and a UTC timestamp,
to the journal ``labels_dir/answers.jsonl`` and fsynced *before* the server answers the page,
which shows the next query only then. So a closed tab, a reload or a crashed browser loses
nothing: the page asks the server where the session stands and resumes at the first
unanswered query. The session's segments are written (atomically) beside it as
``session_<run>_<session>.npz`` when the session starts, so that the journal's labels can be
matched to their segments even if training itself dies mid-session (:func:`read_journal`).

Recovery after a crash: a model resumed from a checkpoint (:func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`)
takes back every journal answer it lacks (:meth:`~sb3_teampref.TeamPbrlSAC.recover_answers`,
:mod:`sb3_teampref.feedback.recovery`). A finished session that did not reach the model goes
straight into its preferences; the session that training died in is re-opened when the resumed
run reaches it in its schedule: the same segments (the session file keeps their scenes), the
answers already given filled in, so the page asks only the queries still unanswered.

Security (:class:`~sb3_teampref.localweb.server.LocalServer`, shared with the study pages):
the server binds ``127.0.0.1`` unless another ``host`` is given; every request must carry the
run's random token (``?token=`` or an ``X-Token`` header) or gets 403; a label must be 0, 0.5,
1 or ``"skip"`` and name a query of the open session; request bodies are limited to
:data:`MAX_BODY_BYTES`; the page is served with a content security policy that lets it load
nothing but its own frames and API; nothing else is served.
"""

from __future__ import annotations

import difflib
import inspect
import io
import math
import os
import re
import secrets
import threading
import time
import warnings
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.data.atomic import atomic_write
from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.envs.team_colors import team_legend
from sb3_teampref.feedback.recovery import JournalSession, journal_sessions
from sb3_teampref.feedback.teachers import Teacher
from sb3_teampref.localweb import journal
from sb3_teampref.localweb.server import (
    MAX_BODY_BYTES,
    HttpError,
    LocalServer,
    RawReply,
    Route,
    check_host_port,
    check_token,
    page_template,
)

__all__ = ["JOURNAL_NAME", "MAX_BODY_BYTES", "WebTeacher", "read_journal"]

#: The journal of answers in ``labels_dir``: one JSON object a line, fsynced line by line.
JOURNAL_NAME = "answers.jsonl"
#: Tallest JPEG strip of one segment's frames (the format's limit is 65 535 pixels).
_MAX_STRIP_HEIGHT = 65_000
_FRAMES = r"/frames/(\d+)/(\d+)/([01])\.jpg"


def _parse_label(value: Any) -> float:
    """A label as the page sends it (0, 0.5, 1 or ``"skip"``) as the teacher returns it."""
    if value == "skip":
        return float("nan")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if math.isnan(value):
            return float("nan")
        if value in (0, 0.5, 1):
            return float(value)
    raise HttpError(HTTPStatus.BAD_REQUEST, f'label must be 0 (left), 1 (right), 0.5 (equal) or "skip", got {value!r}')


def _label_json(label: float) -> float | str:
    return "skip" if math.isnan(label) else float(label)


def read_journal(path: str | Path) -> list[dict[str, Any]]:
    """The records of a web teacher's journal, oldest first.

    Each record has ``event`` (``"session"``: a session started, with its ``queries`` count
    and ``segments`` file; ``"label"``: an answer, ``label`` 0, 0.5, 1 or ``"skip"``;
    ``"timeout"``: the session ended with ``queries`` unanswered), ``run``, ``session`` and
    ``time`` (UTC, ISO 8601). With :attr:`WebTeacher.repeat_pairs`, a session's record lists
    its ``repeats`` (``query``: the shown query, ``session``, ``of_query``: the pair it asks
    again), shown after its ``queries`` own ones, and a repeat's ``label`` has ``repeat_of``
    ``[session, query]``. A last line cut short by a crash is left out.

    :param path: the journal, or the ``labels_dir`` that holds it.
    """
    path = Path(path)
    return journal.read_journal(path / JOURNAL_NAME if path.is_dir() else path)


@dataclass
class _Session:
    """One feedback session on the page."""

    index: int
    n: int
    steps: int
    labels: np.ndarray
    answered: np.ndarray
    strips: list[tuple[bytes, bytes]] = field(default_factory=list)
    frame_size: tuple[int, int] = (0, 0)
    fps: float = 1.0
    deadline: float | None = None
    ready: bool = False
    closed: bool = False
    #: shown query -> the (session, query) it repeats (:attr:`WebTeacher.repeat_pairs`)
    repeat_of: dict[int, tuple[int, int]] = field(default_factory=dict)

    def next_query(self) -> int | None:
        missing = np.flatnonzero(~self.answered)
        return int(missing[0]) if missing.size else None


class WebTeacher(Teacher):
    """A real person labels each session's segment pairs on a local web page.

    It starts its server when built and prints ``Label at http://127.0.0.1:PORT/?token=...``
    (:attr:`url`); open it in a browser (Chromium, Firefox). ``TeamPbrlSAC(...,
    teacher=WebTeacher())`` or ``teacher="web"`` makes the training env record what the
    replay needs (:meth:`attach`); a model saved with it and loaded again starts a new server,
    with a new token, when it learns again.

    :param host: the address to listen on; ``127.0.0.1`` keeps the page on this machine.
    :param port: the TCP port, 0 for a free one (see :attr:`url`).
    :param token: the secret every request must carry, at least 16 URL-safe characters;
        default: a new random one per run (``secrets``).
    :param timeout: seconds a person has for a session, counted from when its last query is
        drawn; the queries still unanswered then are skipped (``NaN``). ``None``: wait.
    :param labels_dir: the folder of the answer journal (:data:`JOURNAL_NAME`) and of each
        session's segments, made when the first session starts.
    :param frame_size: ``(width, height)`` of a frame in pixels; default 320 x 240 for MuJoCo,
        480 x 120 for MA Highway.
    :param jpeg_quality: JPEG quality of the frames, 1 to 95.
    :param repeat_pairs: pairs answered in an earlier session (not skipped) to ask again, for a
        consistency check: each session after the first appends up to the ones still due, drawn
        with the teacher's random generator, after its own queries. Their answers are journalled
        with ``repeat_of`` (the session and query they repeat) and never reach the model: the
        labels returned are the session's own. A re-opened session gets no repeats; a resumed
        run draws them from the sessions it labels itself.
    :param seed: seeds the draw of the repeated pairs (a person is not seeded).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        timeout: float | None = None,
        labels_dir: str | os.PathLike = "web_labels",
        frame_size: tuple[int, int] | None = None,
        jpeg_quality: int = 80,
        repeat_pairs: int = 0,
        seed: int | None = None,
    ):
        super().__init__(seed)
        check_host_port(host, port)
        if token is not None:
            check_token(token)
        if timeout is not None and not (
            isinstance(timeout, (int, float)) and not isinstance(timeout, bool) and math.isfinite(timeout) and timeout > 0
        ):
            raise ValueError(f"timeout must be a number of seconds > 0, or None to wait for every answer, got {timeout!r}")
        if not isinstance(labels_dir, (str, os.PathLike)):
            raise ValueError(f"labels_dir must be a folder path, got {labels_dir!r}")
        if frame_size is not None and not (
            isinstance(frame_size, (tuple, list))
            and len(frame_size) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) and 16 <= v <= 1920 for v in frame_size)
        ):
            raise ValueError(f"frame_size must be (width, height) in pixels, each in [16, 1920], got {frame_size!r}")
        if not isinstance(jpeg_quality, int) or isinstance(jpeg_quality, bool) or not 1 <= jpeg_quality <= 95:
            raise ValueError(f"jpeg_quality must be an integer in [1, 95], got {jpeg_quality!r}")
        if not isinstance(repeat_pairs, int) or isinstance(repeat_pairs, bool) or repeat_pairs < 0:
            raise ValueError(f"repeat_pairs must be an integer >= 0, got {repeat_pairs!r}")
        self.host, self.requested_port, self._given_token = host, port, token
        self.timeout = None if timeout is None else float(timeout)
        self.labels_dir = Path(labels_dir)
        self.frame_size = None if frame_size is None else (int(frame_size[0]), int(frame_size[1]))
        self.jpeg_quality = jpeg_quality
        self.repeat_pairs = repeat_pairs
        #: repeated pairs asked so far (:attr:`repeat_pairs` in all)
        self.repeats_asked = 0
        #: sessions labelled so far (``TeamPbrlSAC`` sets it to its own count in :meth:`attach`)
        self.sessions = 0
        #: the team env id and base env kwargs the segments are replayed in (:meth:`attach`)
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        #: seconds the last session took to draw and encode all its frames (the segments
        #: file included), and until its first query could be shown
        self.last_render_seconds: float | None = None
        self.last_first_query_seconds: float | None = None
        #: the runs this one resumed from, oldest first: whose journal records a resumed model takes back
        self.past_runs: list[str] = []
        self._init_runtime()
        self.start()

    @classmethod
    def from_params(cls, params: dict[str, Any], seed: int | None = None) -> WebTeacher:
        """A teacher from ``teacher_kwargs`` (``teacher="web"``); unknown keys raise a ``TypeError``."""
        known = [name for name in inspect.signature(cls.__init__).parameters if name not in ("self", "seed")]
        for key in params:
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; it takes {known}"
                raise TypeError(f"teacher_kwargs for teacher='web' got an unknown WebTeacher argument {key!r}{hint}")
        return cls(**params, seed=seed)

    def _init_runtime(self) -> None:
        self.token = self._given_token or secrets.token_urlsafe(24)
        #: a short random id of this run, in every journal record and segments file name
        self.run_id = secrets.token_hex(4)
        self.port: int | None = None
        self._cond = threading.Condition()
        self._server: LocalServer | None = None
        self._session: _Session | None = None
        self._replay: Any = None
        self._journal: journal.Journal | None = None
        #: the interrupted session to re-open at its index (:meth:`recover_sessions`)
        self._reopen: JournalSession | None = None
        #: the answered pairs a later session may repeat: (session, query, their scenes)
        self._repeatable: list[tuple[int, int, np.ndarray]] = []

    # ------------------------------------------------------------------ server
    def start(self) -> str:
        """Start the server (once) and print where to label; return :attr:`url`."""
        if self._server is not None:
            return self.url
        routes = [
            Route("GET", "/api/state", lambda match, body: self._state()),
            Route("GET", _FRAMES, self._frames),
            Route("POST", "/api/label", lambda match, body: self._answer(body)),
        ]
        server = LocalServer("WebTeacher", self.host, self.requested_port, self.token, self._page, routes)
        server.start()
        self._server, self.port = server, server.port
        print(f"Label at {self.url}", flush=True)
        return self.url

    @property
    def url(self) -> str:
        """The labelling page, token included: ``http://127.0.0.1:PORT/?token=...``."""
        if self._server is None:
            self.start()
        return self._server.url

    def close(self) -> None:
        """Stop the server, close the journal and the render env; a later session starts them again."""
        with self._cond:
            if self._session is not None:
                self._session.closed = True
            self._cond.notify_all()
        if self._server is not None:
            self._server.close()
        if self._journal is not None:
            self._journal.close()
        if self._replay is not None:
            self._replay.env.close()
        self._server = self._journal = self._replay = None

    def __enter__(self) -> WebTeacher:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __getstate__(self) -> dict[str, Any]:
        # Saved with the model: the settings and the count, not the server, the journal or the env.
        runtime = ("token", "run_id", "port", "_cond", "_server", "_session", "_replay", "_journal", "_reopen", "_repeatable")
        state = {key: value for key, value in self.__dict__.items() if key not in runtime}
        return {**state, "past_runs": [*getattr(self, "past_runs", []), self.run_id]}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update({"past_runs": [], "repeat_pairs": 0, "repeats_asked": 0, **state})  # saved before: none
        self._init_runtime()  # a new token and run; the server starts with the next attach() or label()

    # ------------------------------------------------------------------ recovery
    def recover_sessions(self, first_session: int, margin: int = 0) -> list[JournalSession]:
        """The journal's sessions of :attr:`past_runs` from ``first_session`` on; keep the unfinished one to re-open.

        The finished sessions are returned for the model to store; an unfinished last one is
        re-opened by :meth:`label` at its index (:meth:`pending_queries`), its answers filled in.

        :param first_session: the first session the model does not hold.
        :param margin: the model's stored steps at each end of a segment (SURF's ``w``): the
            session files hold only the labelled centre, so with a margin nothing is recovered
            (a warning says so).
        :raises FileNotFoundError: for a journal session whose segments file is missing, naming it.
        """
        sessions = journal_sessions(self.labels_dir, JOURNAL_NAME, self.past_runs, first_session)
        if sessions and margin:
            warnings.warn(
                f"{self.labels_dir / JOURNAL_NAME}: the answers of session(s) {[s.session for s in sessions]} are not "
                f"recovered: the session files hold only the labelled centre, and this model stores {margin} more "
                "steps at each end of a segment (SURF)",
                UserWarning,
                stacklevel=2,
            )
            return []
        self._reopen = None
        if sessions and not sessions[-1].finished:
            if sessions[-1].queries.render_states is None:
                warnings.warn(
                    f"{sessions[-1].segments} holds no scenes to draw (written before sessions were re-opened): session "
                    f"{sessions[-1].session}'s {int(sessions[-1].answered.sum())} answers are not recovered",
                    UserWarning,
                    stacklevel=2,
                )
            else:
                self._reopen = sessions[-1]
            sessions = sessions[:-1]
        return sessions

    def pending_queries(self, session: int) -> SegmentPairs | None:
        """The segments of the interrupted session to re-open at index ``session``, if any."""
        reopen = self._reopen
        return reopen.queries if reopen is not None and reopen.session == session else None

    # ------------------------------------------------------------------ teacher
    def attach(self, model: Any) -> None:
        """Make the model's envs record the scenes to replay (``TeamPbrlSAC.learn()`` calls it).

        :raises ValueError: for a model whose env is not a registered team domain.
        """
        from sb3_teampref.envs.registry import DOMAINS
        from sb3_teampref.envs.replay import base_env_kwargs

        env_id = getattr(model, "team_env_id", None)
        if env_id not in DOMAINS:
            raise ValueError(
                "WebTeacher replays segments in the team's own env: give TeamPbrlSAC a registered team env id "
                f"(e.g. 'MAHalfCheetah-v0') or an env made by gym.make of one, got env id {env_id!r}"
            )
        env = model.get_env()
        spec = env.get_attr("spec")[0]
        self.env_id, self.env_kwargs = env_id, base_env_kwargs(spec.kwargs if spec is not None else {})
        env.env_method("record_render_states", True)
        self.sessions = int(model.feedback_sessions)
        self.start()

    def label(self, queries: SegmentPairs) -> np.ndarray:
        """Serve the session, wait for the person's answers (or the timeout), return them."""
        if queries.render_states is None:
            raise ValueError(
                "WebTeacher needs the segments' recorded scenes (SegmentPairs.render_states): use it as TeamPbrlSAC's "
                "teacher, whose learn() has the env record them from the first step"
            )
        replay = self._scene_replay()
        replay.check_rows(queries.render_states)  # every step drawable, before anything is shown or written
        self.start()
        n, steps = len(queries), int(queries.render_states.shape[2])
        index = self.sessions
        reopen, self._reopen = self._reopen, None
        if reopen is not None and (
            reopen.session != index or not np.array_equal(reopen.queries.observations, queries.observations)
        ):
            reopen = None  # not the interrupted session's queries
        repeats = self._draw_repeats(steps) if reopen is None else []
        scenes = queries.render_states
        if repeats:
            scenes = np.concatenate([scenes, np.stack([r[2] for r in repeats])])
        shown = len(scenes)
        session = _Session(
            index, shown, steps, np.full(shown, np.nan, dtype=np.float32), np.zeros(shown, dtype=bool), fps=replay.fps
        )
        session.repeat_of = {n + j: (s, q) for j, (s, q, _) in enumerate(repeats)}
        segments = f"session_{self.run_id}_{index:04d}.npz"
        clock = time.perf_counter()
        self.labels_dir.mkdir(parents=True, exist_ok=True)
        arrays = {
            "observations": queries.observations,
            "joint_actions": queries.joint_actions,
            "true_rewards": queries.true_rewards,
            "buffer_indices": queries.buffer_indices,
            "render_states": queries.render_states,
        }
        atomic_write(self.labels_dir / segments, lambda file: np.savez_compressed(file, **arrays))
        with self._cond:
            record = {"event": "session", "run": self.run_id, "session": index, "queries": n, "segments": segments}
            if repeats:  # shown after the session's own queries: query n + j repeats (session, query)
                record["repeats"] = [{"query": q, "session": s, "of_query": oq} for q, (s, oq) in session.repeat_of.items()]
            self._log({**record, "reopens": reopen.run} if reopen is not None else record)
            if reopen is not None:  # the answers given before the crash, journalled again under this run
                for query in np.flatnonzero(reopen.answered):
                    label = float(reopen.labels[query])
                    self._log(
                        {
                            "event": "label",
                            "run": self.run_id,
                            "session": index,
                            "query": int(query),
                            "label": _label_json(label),
                            "recovered_from": reopen.run,
                        }
                    )
                    session.labels[query], session.answered[query] = label, True
            self._session = session
            self._cond.notify_all()
        print(f"[web] session {index}: {shown} queries to label at {self.url}", flush=True)
        try:
            for i in range(shown):
                frames = [replay.draw_segment(scenes[i, side]) for side in (0, 1)]
                strips = (self._encode(frames[0]), self._encode(frames[1]))
                with self._cond:
                    session.frame_size = (int(frames[0].shape[2]), int(frames[0].shape[1]))
                    session.strips.append(strips)
                    self._cond.notify_all()
                if i == 0:
                    self.last_first_query_seconds = time.perf_counter() - clock
            self.last_render_seconds = time.perf_counter() - clock
            with self._cond:
                session.ready = True
                if self.timeout is not None:
                    session.deadline = time.monotonic() + self.timeout
                while not session.answered.all() and not session.closed:
                    left = None if session.deadline is None else session.deadline - time.monotonic()
                    if left is not None and left <= 0:
                        break
                    self._cond.wait(0.5 if left is None else min(0.5, left))
                missing = np.flatnonzero(~session.answered)
                if missing.size:
                    self._log({"event": "timeout", "run": self.run_id, "session": index, "queries": missing.tolist()})
                labels = session.labels[:n].copy()
        finally:
            with self._cond:
                session.closed = True
                self._cond.notify_all()
        self.sessions += 1
        if self.repeats_asked < self.repeat_pairs:  # this session's answers may be asked again later
            for query in np.flatnonzero(~np.isnan(labels)):
                self._repeatable.append((index, int(query), queries.render_states[query].copy()))
        return labels

    def _draw_repeats(self, steps: int) -> list[tuple[int, int, np.ndarray]]:
        """The answered pairs this session asks again (:attr:`repeat_pairs`), taken out of the pool."""
        pool = [r for r in self._repeatable if r[2].shape[1] == steps]
        k = min(self.repeat_pairs - self.repeats_asked, len(pool))
        if k <= 0:
            return []
        chosen = sorted(int(i) for i in self.rng.choice(len(pool), size=k, replace=False))
        repeats = [pool[i] for i in chosen]
        self._repeatable = [r for r in self._repeatable if all(r is not c for c in repeats)]
        self.repeats_asked += k
        return repeats

    def _scene_replay(self) -> Any:
        """The render env's scene replay, built in the labelling thread on first use."""
        if self._replay is None:
            from sb3_teampref.envs.replay import make_render_env, make_scene_replay

            if self.env_id is None:
                raise ValueError("WebTeacher has no env to replay segments in: TeamPbrlSAC.learn() attaches it (attach(model))")
            self._replay = make_scene_replay(make_render_env(self.env_id, self.env_kwargs, self.frame_size))
        return self._replay

    def _encode(self, frames: np.ndarray) -> bytes:
        """One segment's frames as a JPEG strip, the frames stacked from top to bottom."""
        try:
            from PIL import Image
        except ImportError as error:  # pragma: no cover - Pillow comes with gymnasium[mujoco]'s imageio
            raise ImportError("WebTeacher encodes frames with Pillow: pip install 'sb3_teampref[web]'") from error
        steps, height, width = frames.shape[:3]
        if steps * height > _MAX_STRIP_HEIGHT:
            raise ValueError(f"{steps} frames of {height} px do not fit in one JPEG strip: lower frame_size's height")
        out = io.BytesIO()
        Image.fromarray(frames.reshape(steps * height, width, 3)).save(out, format="JPEG", quality=self.jpeg_quality)
        return out.getvalue()

    def _log(self, record: dict[str, Any]) -> None:
        """Append one record to the journal and fsync it (called with the lock held)."""
        if self._journal is None:
            self._journal = journal.Journal(self.labels_dir / JOURNAL_NAME)  # kept open for the run
        self._journal.append(record)

    # ------------------------------------------------------------------ what the server asks
    _page = staticmethod(page_template("sb3_teampref.feedback", "static/label.html"))

    def _state(self) -> dict[str, Any]:
        from sb3_teampref.envs.registry import DOMAINS

        domain = DOMAINS.get(self.env_id) if self.env_id else None
        state: dict[str, Any] = {
            "run": self.run_id,
            "env": self.env_id,
            "description": domain.description if domain is not None else "",
            "team": team_legend(self.env_id) if domain is not None else None,
            "status": "idle",
        }
        with self._cond:
            session = self._session
            if session is None:
                return state
            left = None if session.deadline is None else max(0.0, session.deadline - time.monotonic())
            status = "closed" if session.closed else ("open" if session.ready else "rendering")
            return {
                **state,
                "status": status,
                "session": session.index,
                "n": session.n,
                "rendered": len(session.strips),
                "labels": [_label_json(float(v)) if a else None for v, a in zip(session.labels, session.answered, strict=True)],
                "next": session.next_query(),
                "steps": session.steps,
                "width": session.frame_size[0],
                "height": session.frame_size[1],
                "fps": session.fps,
                "seconds_left": left,
            }

    def _frames(self, match: re.Match[str], body: None) -> RawReply:
        session, query, side = (int(g) for g in match.groups())
        return RawReply(self._strip(session, query, side), "image/jpeg", {"Cache-Control": "private, max-age=86400"})

    def _strip(self, session_index: int, query: int, side: int) -> bytes:
        with self._cond:
            session = self._session
            if session is None or session.index != session_index or query >= len(session.strips):
                raise HttpError(HTTPStatus.NOT_FOUND, f"no frames for query {query} of session {session_index}")
            return session.strips[query][side]

    def _answer(self, body: dict[str, Any]) -> dict[str, Any]:
        if set(body) != {"session", "query", "label"}:
            raise HttpError(
                HTTPStatus.BAD_REQUEST, 'a label request is {"session": s, "query": i, "label": 0 | 0.5 | 1 | "skip"}'
            )
        session_index, query = body["session"], body["query"]
        label = _parse_label(body["label"])
        for name, value in (("session", session_index), ("query", query)):
            if not isinstance(value, int) or isinstance(value, bool):
                raise HttpError(HTTPStatus.BAD_REQUEST, f"{name} must be an integer, got {value!r}")
        with self._cond:
            session = self._session
            if session is None or session.index != session_index:
                current = None if session is None else session.index
                raise HttpError(HTTPStatus.CONFLICT, f"session {session_index} is not the current session ({current})")
            if session.closed:
                raise HttpError(HTTPStatus.CONFLICT, f"session {session_index} is closed")
            if not 0 <= query < len(session.strips):
                raise HttpError(
                    HTTPStatus.BAD_REQUEST,
                    f"query {query} is not a shown query of session {session_index} (0 to {len(session.strips) - 1})",
                )
            if session.answered[query]:
                given = float(session.labels[query])
                if given == label or (math.isnan(given) and math.isnan(label)):
                    return self._state()  # the same answer again (e.g. a retry): nothing to do
                raise HttpError(HTTPStatus.CONFLICT, f"query {query} of session {session_index} is already answered")
            record = {"event": "label", "run": self.run_id, "session": session_index, "query": query, "label": _label_json(label)}
            if query in session.repeat_of:
                record["repeat_of"] = list(session.repeat_of[query])
            self._log(record)
            session.labels[query], session.answered[query] = label, True
            self._cond.notify_all()
        return self._state()

    def __repr__(self) -> str:
        return f"WebTeacher(host={self.host!r}, port={self.port}, timeout={self.timeout}, labels_dir={str(self.labels_dir)!r})"
