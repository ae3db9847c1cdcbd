"""A simulated labelling study participant: a scripted teacher clicks through the real pages in a browser.

For the tests of a labelling study and for the shipped example
(``notebooks/data/labelling_example/``, made by ``notebooks/data/labelling_example.py``) that the
notebook ``notebooks/labeling_study.ipynb`` reports on. :func:`simulate_labelling` runs one
participant's ``sb3-teampref study run`` (:mod:`~sb3_teampref.study.cli`) in a thread and drives
a real browser through the consent, the instructions and every query of the labelling page, each
segment pair answered by ``answer(pair)``: the oracle teacher's label for a participant who answers
by the true reward, a coin for one who answers at random. The journals it leaves are a
participant's in form, not in timing (it answers as soon as a pair is shown); it is not a person:
the example's numbers say nothing about people.

The browser is any :class:`LabellingBrowser`: a thin layer over selenium or Marionette, such as
the headless Chromium of :func:`~sb3_teampref.study.browsers.headless_chromium` or the test
suite's Firefox (``tests/test_web_teacher.py``).
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.feedback.web import read_journal
from sb3_teampref.study.labelling_protocol import LabellingProtocol
from sb3_teampref.study.protocol import load_protocol

__all__ = ["LabellingBrowser", "free_port", "shown_pair", "simulate_labelling"]

#: The labelling page's button for each answer: Left, Right, Equal.
_BUTTONS = {0.0: "btn-left", 1.0: "btn-right", 0.5: "btn-equal"}


class LabellingBrowser(Protocol):
    """What :func:`simulate_labelling` asks of a browser: the page's elements by id."""

    #: The exceptions the driver raises while a page is between two loads or its server is gone.
    errors: tuple[type[BaseException], ...]

    def open(self, url: str) -> None:
        """Load ``url`` in the current tab."""

    def element(self, element_id: str) -> Any:
        """The element ``element_id`` (WebDriver's: ``.click()``, ``.is_enabled()``, ``.get_attribute()``)."""

    def text(self, element_id: str) -> str:
        """The text of the element ``element_id``."""

    def body(self) -> Any:
        """The page's ``<body>`` (its ``data-page`` and ``data-query`` attributes)."""

    def until(self, predicate: Callable[[], Any], what: str) -> None:
        """Wait for ``predicate()``, failing with ``what`` in the message when it never holds."""


def free_port(host: str = "127.0.0.1") -> int:
    """A port nobody listens on now at ``host`` (another program may take it before it is used).

    :param host: the address.
    """
    with socket.socket() as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


def _listening(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
    except OSError:
        return False


def shown_pair(labels_dir: str | os.PathLike, session: int, query: int) -> SegmentPairs:
    """Query ``query`` of feedback session ``session`` as the labelling page shows it: the
    session's own segment pair, or for a repeat the earlier pair it asks again.

    :param labels_dir: the participant's ``labels/`` (the WebTeacher's journal and segments).
    :param session: the feedback session.
    :param query: the query's index in that session (its own queries first, then the repeats).
    :return: the one pair, with its true rewards.
    :raises KeyError: when the journal has no such session.
    """
    labels_dir = Path(labels_dir)
    record = {r["session"]: r for r in read_journal(labels_dir) if r["event"] == "session"}[session]
    if query >= record["queries"]:
        repeat = record["repeats"][query - record["queries"]]
        return shown_pair(labels_dir, repeat["session"], repeat["of_query"])
    with np.load(labels_dir / record["segments"]) as data:
        keys = ("observations", "joint_actions", "true_rewards", "buffer_indices")
        return SegmentPairs(*(data[k][[query]] for k in keys))


def simulate_labelling(
    browser: LabellingBrowser,
    study: str | Path,
    participant: str,
    root: str | os.PathLike,
    answer: Callable[[SegmentPairs], float],
    port: int | None = None,
    timeout: float = 120.0,
) -> dict[tuple[int, int], float]:
    """Run ``sb3-teampref study run STUDY --participant ID --root ROOT --port PORT`` in a thread
    and take part in ``browser``: consent, the instructions, then every query of every feedback
    session answered ``answer(pair)`` until the participant's run (training, evaluation) is over.

    :param browser: the browser that clicks.
    :param study: a labelling study's protocol: a shipped name or a YAML file.
    :param participant: their participant id (one of the protocol's, not yet enrolled).
    :param root: the folder of the studies' folders (``study run --root``).
    :param answer: the label of a shown pair (:func:`shown_pair`): 0 Left, 1 Right or 0.5 Equal.
    :param port: the port of the study's page; default a free one.
    :param timeout: seconds for the page to start listening and for the run to end after the last query.
    :return: the labels clicked, by (session, query).
    :raises ValueError: for a study that is not a labelling study, a bad port or timeout, a
        non-callable ``answer`` (all before the run), or an answer that is no button.
    :raises RuntimeError: when a page is not as a participant finds it, or the run does not end.
    """
    protocol = load_protocol(study)
    if not isinstance(protocol, LabellingProtocol):
        raise ValueError(f"study {str(study)!r} is not a labelling study (kind: labelling)")
    protocol.condition_of(participant)  # ParticipantError for an id that is not the protocol's
    if not callable(answer):
        raise ValueError(f"answer must be a function of a segment pair, got {answer!r}")
    if not timeout > 0:
        raise ValueError(f"timeout must be a number of seconds > 0, got {timeout!r}")
    port = free_port() if port is None else port
    if not (isinstance(port, int) and 0 < port < 65536):
        raise ValueError(f"port must be an integer from 1 to 65535, got {port!r}")
    folder = Path(root) / protocol.name / participant
    from sb3_teampref.study.cli import main as study_main

    errors: list[BaseException] = []

    def run() -> None:
        try:
            study_main(["run", str(study), "--participant", participant, "--root", str(root), "--port", str(port)])
        except BaseException as error:  # re-raised in the caller's thread
            errors.append(error)

    def check(holds: bool, what: str) -> None:
        if errors:
            raise errors[0]
        if not holds:
            raise RuntimeError(f"participant {participant}: {what}")

    server = threading.Thread(target=run, daemon=True, name=f"study run {participant}")
    server.start()
    deadline = time.monotonic() + timeout
    while not _listening(port):
        check(server.is_alive(), "study run ended before its page listened")
        check(time.monotonic() < deadline, f"the page did not listen on port {port} within {timeout} s")
        time.sleep(0.05)
    token = json.loads((folder / "participant.json").read_text())["token"]
    browser.open(f"http://127.0.0.1:{port}/?token={token}")
    page = lambda: browser.body().get_attribute("data-page")  # noqa: E731
    browser.until(lambda: page() == "welcome" and "robot" in browser.text("welcome-text"), "the welcome page")
    check(not browser.element("btn-welcome").is_enabled(), "the welcome page goes on without consent")
    browser.element("consent").click()
    browser.element("btn-welcome").click()
    browser.until(lambda: page() == "instructions", "the instructions")
    check("Left or Right" in browser.text("instructions-text"), "the instructions do not say 'Left or Right'")
    browser.element("btn-instructions").click()
    browser.until(lambda: page() == "labelling" and "token=" in browser.element("label-link").get_attribute("href"), "link")
    browser.open(browser.element("label-link").get_attribute("href"))
    labels_dir = folder / "labels"
    clicked: dict[tuple[int, int], float] = {}

    def shown() -> tuple[int, int] | None:
        query = browser.body().get_attribute("data-query")
        if query is None or not browser.element("btn-left").is_enabled():
            return None
        shown_at = (int(browser.text("session").strip("()").split()[1]), int(query))
        return shown_at if shown_at not in clicked else None

    while server.is_alive():
        try:
            at = shown()
        except browser.errors:  # the page between two loads, or its server gone at the end
            at = None
        if at is None:
            time.sleep(0.05)
            continue
        label = float(answer(shown_pair(labels_dir, *at)))
        if label not in _BUTTONS:
            raise ValueError(f"answer gave {label!r} for query {at[1]} of session {at[0]}; a label is 0, 1 or 0.5")
        browser.element(_BUTTONS[label]).click()
        clicked[at] = label
    server.join(timeout)
    check(not server.is_alive(), f"study run did not end within {timeout} s of the last query")
    return clicked
