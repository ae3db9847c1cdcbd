"""No answer lost when training dies: a web teacher's journal answers come back on resume (issue 40).

The browser test kills a real training process (``SIGKILL``) mid-session, after a person answered
2 of its 4 queries in Chromium or Firefox, and resumes it from its checkpoint. Design: the
checkpoint (step 10) is older than the session (step 12), so the resumed model holds none of the
session; :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint` reads the journal, and the web teacher re-opens
the interrupted session when the resumed schedule reaches it, on the segments of its session file
(their scenes included), with the 2 answers filled in. The page then asks only queries 3 and 4:
no fresh draw, so the person's 2 answers stay on the segments they were given for, and the
session's 4 queries are what the budget spends.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest
from test_web_teacher import WEB_SCHEDULE, _chromium, _firefox, wait_for

from sb3_teampref import PreferenceDataset, TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import load_checkpoint
from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.feedback import WebTeacher, read_journal

#: The browser test's schedule: as small as a session of 4 queries allows.
SCHEDULE = {**WEB_SCHEDULE, "learning_starts": 12, "segment_length": 5, "batch_size": 8}
#: Seconds to wait for the training process or the page: a process starts in ~10 s on an idle
#: machine, but far slower on one whose cores are busy.
SLOW = 600.0
#: One training process: 16 steps, a checkpoint at step 10, the one session of 4 queries at step 12
#: (of 5 steps each; frames of 160 x 120 pixels).
TRAIN = """
import json, sys
from pathlib import Path
from sb3_teampref import TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import TeamCheckpointCallback, latest_checkpoint, load_checkpoint

work, schedule = Path(sys.argv[1]), json.loads(sys.argv[2])
latest = latest_checkpoint(work / "checkpoints")
if latest is None:
    model = TeamPbrlSAC(
        "MAHalfCheetah-v0", teacher="web", teacher_kwargs={"labels_dir": str(work / "web"), "frame_size": (160, 120)},
        preferences_path=str(work / "labels.npz"), **schedule,
    )
else:
    model = load_checkpoint(latest)
    pending = model.teacher.pending_queries(model.feedback_sessions)
    print("RESUMED", json.dumps({"step": model.num_timesteps, "labels_queried": model.labels_queried,
          "pending": None if pending is None else len(pending)}), flush=True)
model.learn(16 - model.num_timesteps, callback=TeamCheckpointCallback(10, work / "checkpoints"),
            reset_num_timesteps=latest is None)
print("DONE", json.dumps({"labels_queried": model.labels_queried, "labels_left": model.labels_left,
      "sessions": model.feedback_sessions}), flush=True)
"""


class Trainer:
    """The training process, its stdout read line by line in a thread."""

    def __init__(self, work):
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        self.process = subprocess.Popen(
            [sys.executable, "-c", TRAIN, str(work), json.dumps(SCHEDULE)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))

    def line(self, prefix: str, seconds: float | None = None) -> str:
        def found():
            if self.process.poll() is not None and not self.reader.is_alive():
                hit = [line for line in self.lines if line.startswith(prefix)]
                if not hit:
                    raise AssertionError(f"training exited with {self.process.returncode}:\n" + "\n".join(self.lines[-30:]))
            return next((line for line in self.lines if line.startswith(prefix)), None)

        return wait_for(found, seconds or SLOW, f"{prefix!r} from the training process")[len(prefix) :].strip()

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(30)


@pytest.fixture(params=["chromium", "firefox"])
def browser(request, tmp_path):
    if request.param == "chromium":
        yield from _chromium()
    else:
        yield from _firefox(tmp_path / "firefox-profile")


def test_a_killed_run_resumes_its_session_and_the_page_asks_only_the_unanswered(tmp_path, browser):
    web = tmp_path / "web"

    def until(predicate, what):  # generous: training starts, steps and draws frames meanwhile
        def holds():
            try:
                return predicate()
            except browser.errors:
                return False

        wait_for(holds, SLOW, what)

    def shows(query):
        until(
            lambda: (
                browser.text("progress") == f"Query {query + 1} of 4"
                and browser.body().get_attribute("data-query") == str(query)
                and browser.element("btn-left").is_enabled()
            ),
            f"query {query} on the page",
        )

    def labels_of(run):
        return [(r["query"], r["label"]) for r in read_journal(web) if r["event"] == "label" and r["run"] == run]

    first = Trainer(tmp_path)
    try:
        browser.open(first.line("Label at"))
        shows(0)
        assert browser.text("session") == "(session 0)"
        browser.element("btn-left").click()
        shows(1)
        browser.element("btn-right").click()
        shows(2)
        run1 = read_journal(web)[0]["run"]
        assert labels_of(run1) == [(0, 0.0), (1, 1.0)]
        first.process.send_signal(signal.SIGKILL)  # training dies mid-session
        first.kill()
        assert first.process.returncode == -signal.SIGKILL
    finally:
        first.kill()
    assert not (tmp_path / "labels.npz").exists()  # the session never ended: only the journal has the answers
    segments = np.load(web / f"session_{run1}_0000.npz")

    second = Trainer(tmp_path)
    try:
        resumed = json.loads(second.line("RESUMED"))
        assert resumed == {"step": 10, "labels_queried": 0, "pending": 4}  # the checkpoint predates the session
        browser.open(second.line("Label at"))
        shows(2)  # not query 1 or 2: they are answered
        assert browser.text("session") == "(session 0)"
        browser.element("btn-equal").click()
        shows(3)
        browser.body().send_keys("0")  # skip
        until(lambda: browser.text("progress").startswith("Session 0 done: 4 of 4 queries answered"), "the end")
        done = json.loads(second.line("DONE"))
        second.process.wait(SLOW)
        assert second.process.returncode == 0, "\n".join(second.lines[-30:])
    finally:
        second.kill()
    assert done == {"labels_queried": 4, "labels_left": 0, "sessions": 1}  # the 4 queries spent the budget once
    records = read_journal(web)
    opened = [r for r in records if r["event"] == "session"]
    run2 = opened[-1]["run"]
    assert len(opened) == 2 and opened[1]["reopens"] == run1 and opened[1]["session"] == 0 and run2 != run1
    assert labels_of(run2) == [(0, 0.0), (1, 1.0), (2, 0.5), (3, "skip")]
    given = [r["query"] for r in records if r["event"] == "label" and r["run"] == run2 and "recovered_from" not in r]
    assert given == [2, 3]  # the page asked only the other two
    saved = PreferenceDataset.load(tmp_path / "labels.npz")
    np.testing.assert_array_equal(saved.labels, [0.0, 1.0, 0.5, np.nan])  # the 2 answers first, then the 2 new
    np.testing.assert_array_equal(saved.observations, segments["observations"])  # on the same segments
    np.testing.assert_array_equal(saved.joint_actions, segments["joint_actions"])
    np.testing.assert_array_equal(np.load(web / f"session_{run2}_0000.npz")["render_states"], segments["render_states"])


# ---------------------------------------------------------------------- the journal read back, unit level
def _pairs(rng, n, steps=10):
    return SegmentPairs(
        rng.normal(size=(n, 2, steps, 17)).astype(np.float32),
        rng.uniform(-1, 1, size=(n, 2, steps, 6)).astype(np.float32),
        rng.normal(size=(n, 2, steps)).astype(np.float32),
        np.zeros((n, 2, 2), dtype=np.int64),
        render_states=rng.normal(size=(n, 2, steps, 18)),
    )


def _write_session(web, run, session, pairs):
    name = f"session_{run}_{session:04d}.npz"
    np.savez_compressed(
        web / name,
        observations=pairs.observations,
        joint_actions=pairs.joint_actions,
        true_rewards=pairs.true_rewards,
        buffer_indices=pairs.buffer_indices,
        render_states=pairs.render_states,
    )
    return {"event": "session", "run": run, "session": session, "queries": len(pairs), "segments": name}


def _label(run, session, query, label):
    return {"event": "label", "run": run, "session": session, "query": query, "label": label}


@pytest.fixture
def resumed(tmp_path):
    """A model whose saved web teacher's run is ``own``, as load_checkpoint returns one."""
    web = tmp_path / "web"
    with WebTeacher(labels_dir=web) as teacher:
        model = TeamPbrlSAC("MAHalfCheetah-v0", teacher=teacher, **WEB_SCHEDULE)
        own = teacher.run_id
        model.teacher = pickle.loads(pickle.dumps(teacher))  # saved and loaded: a new run, the old one past
    assert model.teacher.past_runs == [own] and model.teacher.run_id != own
    web.mkdir()
    yield model, web, own
    model.teacher.close()


@pytest.mark.filterwarnings("ignore:TeamPbrlSAC.learn")
def test_recovery_takes_only_its_own_runs_unsaved_sessions_and_reopens_the_interrupted_one(tmp_path, resumed):
    model, web, own = resumed
    rng = np.random.default_rng(0)
    s0, s1, s2, foreign = _pairs(rng, 4), _pairs(rng, 4), _pairs(rng, 4), _pairs(rng, 4)
    # session 0 reached the label file; session 1 ended (all answered) but not the file; session 2 was cut short
    in_file = PreferenceDataset(10, 17, 6)
    in_file.add(s0, np.array([0, 1, 0, 1], dtype=np.float32), session=0)
    in_file.save(tmp_path / "labels.npz")
    records = [
        _write_session(web, own, 0, s0),
        *[_label(own, 0, q, label) for q, label in enumerate([0.0, 1.0, 0.0, 1.0])],
        _write_session(web, own, 1, s1),
        *[_label(own, 1, q, label) for q, label in enumerate([1.0, "skip", 0.5, 0.0])],
        _write_session(web, "other", 1, foreign),  # another run in the same folder, later
        *[_label("other", 1, q, 1.0) for q in range(4)],
        _write_session(web, own, 2, s2),
        _label(own, 2, 0, 1.0),
        _label(own, 2, 1, 0.0),
        _label("other", 2, 1, 1.0),
        _label("other", 2, 3, 1.0),
    ]
    torn = json.dumps(_label(own, 2, 2, 1.0))[:25]  # the crash cut the last write short
    (web / "answers.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records) + torn)

    assert model.recover_labels(tmp_path / "labels.npz") == 4
    assert model.recover_answers() == 4  # session 1 only: session 0 came from the file, session 2 is re-opened
    np.testing.assert_array_equal(model.preferences.labels, [0, 1, 0, 1, 1, np.nan, 0.5, 0])
    np.testing.assert_array_equal(model.preferences.observations[4:], s1.observations)
    np.testing.assert_array_equal(model.preferences.session, [0] * 4 + [1] * 4)
    assert model.feedback_sessions == 2 and model.labels_queried == 8 and model.feedback_started
    pending = model.teacher.pending_queries(2)
    assert pending is not None and model.teacher.pending_queries(1) is None
    np.testing.assert_array_equal(pending.observations, s2.observations)
    np.testing.assert_array_equal(pending.render_states, s2.render_states)
    reopen = model.teacher._reopen
    np.testing.assert_array_equal(reopen.answered, [True, True, False, False])  # the torn line is not an answer
    np.testing.assert_array_equal(reopen.labels[:2], [1.0, 0.0])  # its own run's, not the other run's 1.0 on query 1
    assert model.recover_answers() == 0  # nothing twice


def test_a_model_of_another_run_takes_nothing_from_the_journal(resumed):
    model, web, _own = resumed
    rng = np.random.default_rng(1)
    records = [_write_session(web, "other", 0, _pairs(rng, 4)), *[_label("other", 0, q, 0.0) for q in range(4)]]
    (web / "answers.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    assert model.recover_answers() == 0 and model.teacher.pending_queries(0) is None
    assert len(model.preferences) == 0 and model.labels_queried == 0


def test_a_journal_session_without_its_segments_file_names_the_file(resumed):
    model, web, own = resumed
    record = _write_session(web, own, 0, _pairs(np.random.default_rng(2), 4))
    (web / record["segments"]).unlink()
    (web / "answers.jsonl").write_text(json.dumps(record) + "\n" + json.dumps(_label(own, 0, 0, 1.0)) + "\n")
    with pytest.raises(FileNotFoundError, match=f"session_{own}_0000.npz, which does not exist"):
        model.recover_answers()


@pytest.mark.filterwarnings("ignore:TeamPbrlSAC.learn")
def test_a_scripted_run_resumes_as_before_and_its_teacher_keeps_no_journal(tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah-v0", preferences_path=str(tmp_path / "labels.npz"), **WEB_SCHEDULE)
    assert model.teacher.recover_sessions(0) == [] and model.teacher.pending_queries(0) is None
    model.learn(40)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "replay_buffer.pkl")
    loaded = load_checkpoint(tmp_path / "model.zip")
    assert loaded.recover_answers() == 0
    np.testing.assert_array_equal(loaded.preferences.labels, model.preferences.labels)
    assert loaded.labels_queried == model.labels_queried == 4
