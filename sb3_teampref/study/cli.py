"""``sb3-teampref study {run,report} STUDY``: a participant's session, and the study's report.

::

    sb3-teampref study run team_cooperation --participant P01       # prints the page's URL, waits
    sb3-teampref study run my_study.yml --participant P02 --root /data/studies
    sb3-teampref study report team_cooperation                       # <root>/team_cooperation/report/

    sb3-teampref study run labelling_example --participant P01      # a labelling study (kind: labelling)
    sb3-teampref study run labelling_example --participant P01 --resume   # after a crash

``STUDY`` is a protocol file or the name of a shipped one (``zoo_configs/studies/``).
``--root`` (default ``runs/studies``) holds one folder per study, one per participant in it.
``run`` checks the protocol, enrols the participant (a new folder: an id already used is
refused and its folder kept as it is), serves their page on ``127.0.0.1`` and returns when
they reach the end page, or at Ctrl-C (what they did so far is in the journal). Bad values are
refused with a message naming them, before any server starts. For a labelling study
(:mod:`~sb3_teampref.study.labelling_run`), ``run`` serves the consent and instruction pages,
then trains the participant's team (their condition is the protocol's assignment) on their
labels and returns once it is evaluated; ``--resume`` goes on from their folder's latest
checkpoint after a crash (their folder is kept, nothing in it is overwritten); ``report``
writes each participant's agreement with the scripted oracle, response times, skip and equal
rates, self-consistency and evaluated return, per condition
(:mod:`~sb3_teampref.study.labelling_report`).
"""

from __future__ import annotations

import argparse
import socket
import sys
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_teampref.study.participants import ParticipantError, enroll
from sb3_teampref.study.protocol import ProtocolError, load_protocol

__all__ = ["DEFAULT_ROOT", "main"]

#: Where studies' folders go unless ``--root`` says otherwise.
DEFAULT_ROOT = Path("runs") / "studies"


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port in [0, 65535] (0: a free one), got {text!r}")
    return value


def _check_free(host: str, port: int) -> None:
    """Bind and release ``host:port`` once, so that a taken port fails before enrolment."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind((host, port))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-teampref study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="one participant's session in the browser", description="one participant's session")
    report = sub.add_parser("report", help="the study's metrics, tests, questionnaire table and figures")
    for p in (run, report):
        p.add_argument("study", help="a protocol file or a shipped protocol's name (team_cooperation)")
        p.add_argument("--root", type=Path, default=DEFAULT_ROOT, help=f"folder of the studies' folders (default {DEFAULT_ROOT})")
    run.add_argument("--participant", required=True, help="a new participant id, e.g. P01")
    run.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    run.add_argument("--port", type=_port, default=0, help="TCP port (default 0: a free one)")
    run.add_argument("--open", action="store_true", help="open the page in this machine's browser")
    run.add_argument(
        "--resume", action="store_true", help="a labelling study: go on with the participant's run from its latest checkpoint"
    )
    report.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Run ``study run`` or ``study report``.

    :param argv: the arguments after ``study``; default ``sys.argv[2:]``.
    """
    args = _parser().parse_args(sys.argv[2:] if argv is None else argv)
    try:
        protocol = load_protocol(args.study)
    except ProtocolError as error:
        raise SystemExit(f"sb3-teampref study: {error}") from None
    from sb3_teampref.study.labelling_protocol import LabellingProtocol

    labelling = isinstance(protocol, LabellingProtocol)
    if args.command == "report":
        _report(protocol, args, labelling)
        return
    if labelling:
        _labelling(protocol, args)
        return
    if args.resume:
        raise SystemExit("sb3-teampref study run: --resume is for a labelling study (kind: labelling)")

    from sb3_teampref.study.server import StudyServer

    _check_address(args)
    try:
        participant = enroll(protocol, args.participant, args.root)
    except ParticipantError as error:
        raise SystemExit(f"sb3-teampref study run: {error}") from None
    server = StudyServer(protocol, participant, args.host, args.port)
    try:
        url = server.start()
    except OSError as error:
        server.close()
        raise SystemExit(f"sb3-teampref study run: {error}") from None
    try:
        print(f"Participant {participant.id} ({' then '.join(participant.order)}): open {url}", flush=True)
        print(f"Their journal: {participant.journal}", flush=True)
        if args.open:
            webbrowser.open(url)
        while not server.wait(1.0):
            pass
        print(f"Participant {participant.id} finished the study.", flush=True)
    except KeyboardInterrupt:
        print(f"\nStopped; participant {participant.id}'s journal keeps what they did.", flush=True)
    finally:
        server.close()


def _report(protocol: Any, args: argparse.Namespace, labelling: bool) -> None:
    """``study report``: the team study's (:mod:`~sb3_teampref.study.report`) or a labelling
    study's (:mod:`~sb3_teampref.study.labelling_report`)."""
    if labelling:
        from sb3_teampref.study.labelling_report import labelling_report as write_report
    else:
        from sb3_teampref.study.report import study_report as write_report
    try:
        report = write_report(protocol, args.root / protocol.name, figures=not args.no_figures)
    except FileNotFoundError as error:
        raise SystemExit(f"sb3-teampref study report: {error}") from None
    print(f"Report of {len(report['participants'])} participants: {args.root / protocol.name / 'report' / 'report.md'}")


def _check_address(args: argparse.Namespace) -> None:
    """Refuse a bad ``--host``/``--port``, or one that cannot be bound, before a folder is made
    for the participant."""
    from sb3_teampref.localweb.server import check_host_port

    try:
        check_host_port(args.host, args.port)
    except ValueError as error:
        raise SystemExit(f"sb3-teampref study run: {error}") from None
    try:
        _check_free(args.host, args.port)
    except OSError as error:
        raise SystemExit(f"sb3-teampref study run: cannot listen on {args.host}:{args.port}: {error}") from None


def _labelling(protocol: Any, args: argparse.Namespace) -> None:
    """A labelling study's ``study run``: checks, enrolment (or the resume's checkpoint), the run."""
    from sb3_teampref.study.labelling_run import resumable_participant, run_participant

    try:
        protocol.condition_of(args.participant)
    except ParticipantError as error:
        raise SystemExit(f"sb3-teampref study run: {error}") from None
    _check_address(args)
    try:
        if args.resume:
            participant, checkpoint = resumable_participant(protocol, args.participant, args.root)
        else:
            participant, checkpoint = enroll(protocol, args.participant, args.root), None
    except ParticipantError as error:
        raise SystemExit(f"sb3-teampref study run: {error}") from None

    def announce(url: str) -> None:
        print(f"Participant {participant.id} ({participant.order[0]}): open {url}", flush=True)
        print(f"Their folder: {participant.folder}", flush=True)
        if args.open:
            webbrowser.open(url)

    try:
        evaluation = run_participant(protocol, participant, args.host, args.port, checkpoint, on_url=announce)
    except KeyboardInterrupt:
        print(f"\nStopped; participant {participant.id}'s folder keeps their answers: --resume goes on", flush=True)
        return
    print(
        f"Participant {participant.id} finished: team return {evaluation['team_return_mean']:.1f} "
        f"+/- {evaluation['team_return_std']:.1f} after {evaluation['labels_queried']} labels",
        flush=True,
    )
