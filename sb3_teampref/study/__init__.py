"""The paper's team cooperation human-subject study, runnable in the browser.

A study is a protocol (:mod:`~sb3_teampref.study.protocol`, ``zoo_configs/studies/*.yml``),
enrolled participants with their own token and folder (:mod:`~sb3_teampref.study.participants`),
each one's session through the six pages of the appendix (:mod:`~sb3_teampref.study.session`,
its games in :mod:`~sb3_teampref.study.game`, its demo replays in :mod:`~sb3_teampref.study.demos`,
its questionnaire in :mod:`~sb3_teampref.study.questionnaire`) served on a local page
(:mod:`~sb3_teampref.study.server`), and the analysis of the journals
(:mod:`~sb3_teampref.study.metrics`, :mod:`~sb3_teampref.study.report`); scripted participants
for a dry run (:mod:`~sb3_teampref.study.simulate`). The command line is
``sb3-teampref study run STUDY --participant P01`` and ``sb3-teampref study report STUDY``
(:mod:`~sb3_teampref.study.cli`).

A labelling study (``kind: labelling``) runs on the same core: its protocol
(:mod:`~sb3_teampref.study.labelling_protocol`), its consent and instruction pages
(:mod:`~sb3_teampref.study.labelling_session`), each participant's training run on their
labels (:mod:`~sb3_teampref.study.labelling_run`), the report of their labelling
(:mod:`~sb3_teampref.study.labelling_metrics`, :mod:`~sb3_teampref.study.labelling_report`), and
simulated participants who label in a browser (:mod:`~sb3_teampref.study.labelling_simulate`,
in headless Chromium: :mod:`~sb3_teampref.study.browsers`).
"""

from sb3_teampref.study.browsers import Browser, BrowserNotFoundError, Chromium, headless_chromium
from sb3_teampref.study.labelling_metrics import LabellingMetrics, labelling_metrics
from sb3_teampref.study.labelling_protocol import LabellingProtocol
from sb3_teampref.study.labelling_report import labelling_report
from sb3_teampref.study.labelling_run import run_participant
from sb3_teampref.study.labelling_session import LabellingSession
from sb3_teampref.study.labelling_simulate import LabellingBrowser, free_port, shown_pair, simulate_labelling
from sb3_teampref.study.metrics import TIME_METRICS, GameMetrics, participant_metrics, questionnaire_answers
from sb3_teampref.study.participants import Participant, ParticipantError, enroll, enrolled
from sb3_teampref.study.protocol import ProtocolError, StudyProtocol, load_protocol, shipped_protocols, write_protocol
from sb3_teampref.study.questionnaire import Question, paper_questionnaire
from sb3_teampref.study.report import paired_tests, study_report
from sb3_teampref.study.server import StudyServer
from sb3_teampref.study.session import PAGES, StudySession
from sb3_teampref.study.simulate import SimulatedParticipant, simulate_study

__all__ = [
    "PAGES",
    "TIME_METRICS",
    "Browser",
    "BrowserNotFoundError",
    "Chromium",
    "GameMetrics",
    "LabellingBrowser",
    "LabellingMetrics",
    "LabellingProtocol",
    "LabellingSession",
    "Participant",
    "ParticipantError",
    "ProtocolError",
    "Question",
    "SimulatedParticipant",
    "StudyProtocol",
    "StudyServer",
    "StudySession",
    "enroll",
    "enrolled",
    "free_port",
    "headless_chromium",
    "labelling_metrics",
    "labelling_report",
    "load_protocol",
    "paired_tests",
    "paper_questionnaire",
    "participant_metrics",
    "questionnaire_answers",
    "run_participant",
    "shipped_protocols",
    "shown_pair",
    "simulate_labelling",
    "simulate_study",
    "study_report",
    "write_protocol",
]
