"""A labelling study on the study core (issue 40): protocol checks, the consent gate, and one
participant who labels by the true reward in headless Chromium while their team trains."""

from __future__ import annotations

import hashlib
import json
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest
from test_web_teacher import _chromium

from sb3_teampref import PreferenceDataset, TeamPbrlSAC
from sb3_teampref.feedback import OracleTeacher, read_journal
from sb3_teampref.study import ParticipantError, enroll, load_protocol
from sb3_teampref.study.labelling_session import LabellingSession
from sb3_teampref.study.labelling_simulate import free_port, simulate_labelling
from sb3_teampref.study.protocol import write_protocol
from sb3_teampref.study.session import SessionError
from sb3_teampref.zoo.cli import main as cli_main


def folder_bytes(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*") if p.is_file()}


# ---------------------------------------------------------------------- the protocol
def test_the_shipped_example_assigns_the_conditions_in_turn_and_the_team_study_is_as_it_was():
    protocol = load_protocol("labelling_example")
    assert protocol.kind == "labelling" and protocol.domain == "MAHalfCheetah-v0"
    assert [protocol.condition_of(p) for p in ("P01", "P02", "P03", "P04")] == ["specified", "flexible"] * 2
    assert protocol.env_kwargs("specified") == {"access_budget": 1.0}
    assert (protocol.config.max_labels, protocol.config.queries_per_session, protocol.repeated_pairs) == (6, 3, 1)
    team = load_protocol("team_cooperation")
    assert not hasattr(team, "kind") and team.order_of("P01", 1) == team.order_for(1) == ("rigid", "adaptive")


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"kind": "labeling"}, "kind must be one of ['team', 'labelling'], got 'labeling'; did you mean 'labelling'?"),
        ({"n_timestep": 5}, "has an unknown key 'n_timestep'; did you mean 'n_timesteps'?"),
        ({"domain": "MAHalfCheeta-v0"}, "domain must be a registered team env id, got 'MAHalfCheeta-v0'; did you mean"),
        ({"conditions": ["specified", "flexibel"]}, "conditions[1] must be one of"),
        ({"conditions": ["specified", "specified"]}, "conditions[1] 'specified' is listed twice"),
        ({"participants": ["P01", "P 02"]}, "participants[1] must be letters, digits, '-' and '_'"),
        ({"assignment": "random"}, "assignment must be one of ['counterbalanced'], got 'random'"),
        ({"assignment": {"P01": "specified", "P05": "flexible"}}, "assignment names an unknown participant 'P05'"),
        ({"hyperparams.max_labels": 0}, "max_labels must be a positive integer, got 0"),
        ({"hyperparams.queries_per_sesion": 3}, "unknown hyperparameter 'queries_per_sesion'; did you mean"),
        ({"hyperparams.teacher": "oracle"}, "hyperparams may not set 'teacher'"),
        ({"hyperparams.n_envs": 2}, "hyperparams may not set 'n_envs'"),
        ({"n_timesteps": 20}, "n_timesteps=20 ends before the first feedback session at step 50"),
        ({"repeated_pairs": 4}, "repeated_pairs=4 is more than the 3 pairs answered before the last session"),
        ({"session_timeout": 0}, "session_timeout must be a number of seconds > 0"),
        ({"instructions": None}, "is missing the key 'instructions'"),
    ],
)
def test_bad_labelling_protocols_are_refused_naming_them_before_any_server(tmp_path, changes, message, refused_before_any_server):
    refused_before_any_server(write_protocol("labelling_example", tmp_path, changes, name="labelling_ci"), message)


@pytest.mark.parametrize(
    "participant, message",
    [
        ("P09", "participant 'P09' is not one of study 'labelling_example''s participants ['P01', 'P02', 'P03', 'P04']"),
        ("../P01", "a participant id is letters, digits, '-' and '_'"),
    ],
)
def test_an_unknown_participant_is_refused_before_any_server(tmp_path, participant, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli_main(["study", "run", "labelling_example", "--participant", participant, "--root", str(tmp_path / "studies")])
    assert message in str(exit_.value)
    assert not (tmp_path / "studies").exists() and "open http" not in capsys.readouterr().out
    with pytest.raises(ParticipantError, match=r"P09|letters"):
        enroll(load_protocol("labelling_example"), participant, tmp_path / "studies")
    assert not (tmp_path / "studies" / "labelling_example" / participant).exists()


def test_the_labelling_link_comes_only_after_consent_and_the_instructions(tmp_path):
    protocol = load_protocol("labelling_example")
    participant = enroll(protocol, "P02", tmp_path)
    assert participant.order == ("flexible",)
    session = LabellingSession(protocol, participant, "flexible")
    session.label_url = "http://127.0.0.1:1/?token=secret"
    try:
        view = session.state()
        assert view["page"] == "welcome" and "label_url" not in view and "robot" in view["welcome"]
        with pytest.raises(SessionError, match="consent box"):
            session.advance({"index": 0})
        assert session.advance({"index": 0, "consent": True})["page"] == "instructions"
        assert not session.labelling.is_set()
        view = session.advance({"index": 1})
        assert view["page"] == "labelling" and view["label_url"].endswith("token=secret") and session.labelling.is_set()
        with pytest.raises(SessionError, match="ends with training"):
            session.advance({"index": 2})
    finally:
        session.close()
    events = [(r["event"], r.get("page")) for r in read_journal(participant.journal)]
    assert events == [("session", None), ("page", "welcome"), ("consent", None), ("page", "instructions"), ("page", "labelling")]


# ---------------------------------------------------------------------- a participant in Chromium
def test_a_participant_labels_by_the_true_reward_in_chromium_and_cannot_run_twice(tmp_path, capsys):
    protocol = load_protocol("labelling_example")
    root, port = tmp_path / "studies", free_port()
    folder = root / protocol.name / "P01"
    argv = ["study", "run", "labelling_example", "--participant", "P01", "--root", str(root), "--port", str(port)]
    oracle = OracleTeacher()
    browsers = _chromium()
    try:
        by_the_true_reward = lambda pair: oracle.label(pair)[0]  # noqa: E731
        clicked = simulate_labelling(next(browsers), "labelling_example", "P01", root, by_the_true_reward, port=port)
    finally:
        browsers.close()
    labels_dir = folder / "labels"
    out = capsys.readouterr().out
    assert "Participant P01 (specified): open http://127.0.0.1:" in out and "Participant P01 finished: team return" in out

    # the WebTeacher's journal: two sessions of 3, the second with one pair of the first again
    sessions = {r["session"]: r for r in read_journal(labels_dir) if r["event"] == "session"}
    assert sorted(sessions) == [0, 1] and [sessions[s]["queries"] for s in (0, 1)] == [3, 3]
    assert "repeats" not in sessions[0] and len(sessions[1]["repeats"]) == 1
    repeat = sessions[1]["repeats"][0]
    assert repeat["query"] == 3 and repeat["session"] == 0
    answers = {(r["session"], r["query"]): r for r in read_journal(labels_dir) if r["event"] == "label"}
    assert sorted(answers) == sorted(clicked) == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (1, 3)]
    assert {at: r["label"] for at, r in answers.items()} == clicked
    assert answers[(1, 3)]["repeat_of"] == [0, repeat["of_query"]] and "repeat_of" not in answers[(1, 0)]
    assert clicked[(1, 3)] == clicked[(0, repeat["of_query"])]  # the true reward answers a repeat alike

    # the model's labels: the six own queries, the oracle's on the same pairs; the repeat is not among them
    stored = PreferenceDataset.load(folder / "labels.npz")
    np.testing.assert_array_equal(stored.labels, [clicked[(s, q)] for s in (0, 1) for q in range(3)])
    np.testing.assert_array_equal(stored.labels, OracleTeacher().label(stored))
    model = TeamPbrlSAC.load(folder / "model.zip")
    assert model.num_timesteps == protocol.n_timesteps and model.preferences.n_labelled == 6 and model.feedback_sessions == 2
    assert model.access_budget == 1.0 and model.teacher.repeats_asked == 1  # the condition P01 was assigned
    model.get_env().close()
    evaluation = json.loads((folder / "evaluation.json").read_text())
    assert evaluation["condition"] == "specified" and evaluation["labels_queried"] == 6
    assert np.isfinite(evaluation["team_return_mean"]) and evaluation["n_eval_episodes"] == 1
    assert list((folder / "checkpoints").glob("rl_model_*_steps.zip"))
    events = [r["event"] for r in read_journal(folder / "journal.jsonl")]
    assert events == ["session", "page", "consent", "page", "page", "training_start", "training_end", "page"]

    # a second run of the same participant is refused, and their folder is kept as it is
    before = folder_bytes(folder)
    with pytest.raises(SystemExit, match="'P01' of study 'labelling_example' already has a folder"):
        cli_main(argv)
    with pytest.raises(SystemExit, match="finished their run"):
        cli_main([*argv, "--resume"])
    assert folder_bytes(folder) == before


# ---------------------------------------------------------------------- the report
def _fake_participant(root: Path, protocol, pid: str, answers: list, evaluation: dict | None) -> Path:
    """An enrolled participant whose labels/ holds one session of 4 pairs and one repeat, answered ``answers``."""
    folder = enroll(protocol, pid, root).folder
    labels = folder / "labels"
    labels.mkdir()
    rewards = np.zeros((4, 2, 3), dtype=np.float32)
    rewards[0, 1] = 1.0  # the oracle: right
    rewards[1, 0] = 1.0  # left
    rewards[2, 0] = 2.0  # left
    # pair 3: a tie, the oracle says equal
    np.savez(labels / "session_r_0000.npz", true_rewards=rewards)
    records = [{"event": "session", "run": "r", "session": 0, "queries": 4, "segments": "session_r_0000.npz"}]
    records[0]["repeats"] = [{"query": 4, "session": 0, "of_query": 0}]
    for query, (label, seconds) in enumerate(answers):
        record = {"event": "label", "run": "r", "session": 0, "query": query, "label": label, "seconds": seconds}
        if query == 4:
            record["repeat_of"] = [0, 0]
        records.append(record)
    start, clock = 1_800_000_000.0, 0.0
    lines = []
    for record in records:
        clock += record.pop("seconds", 0.0)
        lines.append(json.dumps({**record, "time": datetime.fromtimestamp(start + clock, timezone.utc).isoformat()}))
    (labels / "answers.jsonl").write_text("\n".join(lines) + "\n")
    if evaluation is not None:
        (folder / "evaluation.json").write_text(json.dumps(evaluation))
    return folder


def test_the_report_computes_agreement_times_rates_and_consistency_per_participant_and_condition(tmp_path):
    protocol = load_protocol("labelling_example")
    root = tmp_path / "studies"
    with pytest.raises(SystemExit, match="no participant has been enrolled"):
        cli_main(["study", "report", "labelling_example", "--root", str(root)])
    assert not root.exists()
    # P01 (specified): right, left, skip, equal (the tie), then the repeat of query 0 answered left
    _fake_participant(
        root,
        protocol,
        "P01",
        [(1, 2.0), (0, 4.0), ("skip", 1.0), (0.5, 3.0), (0, 5.0)],
        {"team_return_mean": 12.5, "team_return_std": 1.0},
    )
    # P02 (flexible): left on all four own pairs, the repeat alike; not finished
    _fake_participant(root, protocol, "P02", [(0, 1.0)] * 5, None)
    cli_main(["study", "report", "labelling_example", "--root", str(root)])
    out = root / "labelling_example" / "report"
    report = json.loads((out / "report.json").read_text())
    p01, p02 = report["participants"]
    assert p01["condition"] == "specified" and p01["answered"] == 4 and p01["labelled"] == 3
    assert p01["agreement"] == 1.0 and p01["oracle_ties"] == 1  # right, left, equal on the tie: all the oracle's
    assert p01["skip_rate"] == 0.25 and p01["equal_rate"] == 0.25
    assert p01["response_time_mean"] == 3.0 and p01["response_time_median"] == 3.0  # 2, 4, 1, 3, 5 s
    assert p01["repeats"] == 1 and p01["consistency"] == 0.0  # right, then left
    assert p01["team_return_mean"] == 12.5 and p01["finished"]
    assert p02["agreement"] == 0.5 and p02["consistency"] == 1.0 and p02["equal_rate"] == 0.0  # left is right on 1 and 2
    assert p02["team_return_mean"] is None and not p02["finished"]
    conditions = {c["condition"]: c for c in report["conditions"]}
    assert conditions["specified"]["participants"] == 1 and conditions["specified"]["agreement_mean"] == 1.0
    assert conditions["flexible"]["finished"] == 0 and conditions["flexible"]["team_return_mean_mean"] is None
    assert "P02: the run is not finished" in " ".join(report["notes"])
    assert report["figures"] == ["labelling_metrics.png"] and (out / "labelling_metrics.png").stat().st_size > 0
    assert (out / "participants.csv").read_text().splitlines()[0].startswith("participant,condition,finished")
    assert "| P01 | specified | 3 | 1.00 |" in (out / "report.md").read_text()
    assert len((out / "conditions.csv").read_text().splitlines()) == 3


def test_the_report_tells_a_truthful_participant_from_a_random_one_labelling_in_chromium(tmp_path):
    """Two participants of the example, 20 labels each, one after the other in one Chromium: P01
    (specified) answers by the true reward, P02 (flexible) Left or Right at random (seeded); then
    ``study report``."""
    from scipy.stats import binom

    n_labels = 20
    changes = {"hyperparams.max_labels": n_labels, "hyperparams.queries_per_session": n_labels // 2}
    path = write_protocol("labelling_example", tmp_path, changes, name="labelling_ci")
    root = tmp_path / "studies"
    oracle, coin = OracleTeacher(), np.random.default_rng(7)
    answers = {"P01": lambda pair: oracle.label(pair)[0], "P02": lambda pair: float(coin.integers(2))}
    clicked = {}
    started = time.monotonic()
    browsers = _chromium()
    try:
        browser = next(browsers)
        for pid, answer in answers.items():
            clicked[pid] = simulate_labelling(browser, path, pid, root, answer)
    finally:
        browsers.close()
    labelling_seconds = time.monotonic() - started
    assert [len(c) for c in clicked.values()] == [n_labels + 1] * 2  # the own queries and one repeat each
    cli_main(["study", "report", str(path), "--root", str(root)])
    out = root / "labelling_ci" / "report"
    report = json.loads((out / "report.json").read_text())
    truthful, random_ = report["participants"]
    assert (truthful["participant"], truthful["condition"], random_["condition"]) == ("P01", "specified", "flexible")
    assert truthful["labelled"] == random_["labelled"] == n_labels
    assert truthful["agreement"] >= 0.9
    # A random Left/Right agrees with the oracle ~ Binomial(20, 0.5) times (no exact ties in
    # continuous rewards). The band is the central 99.8 % interval, [3, 17] of 20, so a correct
    # report fails here with probability binom.cdf(2) + binom.sf(17) = 2 * 211 / 2**20 = 0.0004.
    low, high = binom.interval(0.998, n_labels, 0.5)
    false_failure = binom.cdf(low - 1, n_labels, 0.5) + binom.sf(high, n_labels, 0.5)
    assert (low, high) == (3, 17) and false_failure < 0.001
    assert low / n_labels <= random_["agreement"] <= high / n_labels < 0.9
    for row in (truthful, random_):
        assert row["finished"] and row["skip_rate"] == 0.0 and row["equal_rate"] == 0.0 and row["oracle_ties"] == 0
        assert 0 < row["response_time_median"] <= row["response_time_mean"] * n_labels < labelling_seconds
        assert row["repeats"] == 1 and row["consistency"] in (0.0, 1.0)
        assert np.isfinite(row["team_return_mean"]) and row["team_return_std"] >= 0
    assert truthful["consistency"] == 1.0  # the true reward answers a pair alike twice
    assert {c["condition"]: c["agreement_mean"] for c in report["conditions"]} == {
        "specified": truthful["agreement"],
        "flexible": random_["agreement"],
    }
    assert (out / "labelling_metrics.png").stat().st_size > 0 and "| P02 | flexible | 20 |" in (out / "report.md").read_text()


def test_the_notebook_draws_the_report_from_the_shipped_example_and_tells_the_two_participants_apart(run_notebook):
    """notebooks/labeling_study.ipynb on notebooks/data/labelling_example/ (labelling_example.py):
    P01 answered by the true reward, P02 at random, 20 labels each, in Chromium."""
    outputs = run_notebook("labeling_study.ipynb")
    assert outputs[0]["text"] == "2 simulated participants: P01, P02\nnotes: none\n"
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 1
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    for text in ("agreement", "response_time_median", "skip_rate", "equal_rate", "consistency", "team_return_mean"):
        assert text in html, text
    said = outputs[-1]["data"]["text/markdown"]
    assert "**P01** (answers by the true reward) agrees with the oracle on 1.00 of its 20 pairs (>= 0.9)" in said
    assert "**P02** (answers at random) on 0.60 of 20, about 0.5: inside the chance band [0.15, 0.85]" in said
