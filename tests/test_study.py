"""The team cooperation study: protocol checks, participants, the server, the metrics, and two
simulated participants through the six pages in real Chromium and Firefox, then the report."""

from __future__ import annotations

import itertools
import json
import re
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from test_web_teacher import _chromium, _firefox

from sb3_teampref.envs.kitchen import ACTIONS, PERSON_PLANS, ReactivePerson, TeamKitchenEnv, suggested_action
from sb3_teampref.localweb import page_template, read_journal
from sb3_teampref.study import (
    PAGES,
    ParticipantError,
    StudyServer,
    enroll,
    free_port,
    load_protocol,
    paired_tests,
    participant_metrics,
)
from sb3_teampref.study.cli import main as study_main
from sb3_teampref.study.protocol import write_protocol
from sb3_teampref.zoo.cli import main as cli_main


# ---------------------------------------------------------------------- protocol and participants
def test_the_shipped_protocol_is_the_papers_study():
    protocol = load_protocol("team_cooperation")
    assert [(t.name, t.helper, t.plan) for t in protocol.treatments] == [
        ("adaptive", "adaptive", None),
        ("rigid", "rigid", "rigid"),
    ]
    assert protocol.order_for(0) == ("adaptive", "rigid") and protocol.order_for(1) == ("rigid", "adaptive")
    relative = [q for q in protocol.questionnaire if q.treatment is None]
    per_case = [q for q in protocol.questionnaire if q.treatment is not None]
    assert len(relative) == 8 and {(q.scale.low, q.scale.high) for q in relative} == {(1, 7)}
    assert len(per_case) == 8 and {(q.scale.low, q.scale.high) for q in per_case} == {(1, 5)}
    assert relative[0].text == "How mentally demanding was completing the overall task, relatively in the two cases?"
    assert [q.focus for q in per_case[:4]] == [
        "Deciding next action",
        "Understanding other agent's Intention",
        "Adapting to other agent",
        "Relying on the other agent",
    ]
    assert "highlighted in red" in protocol.treatment("rigid").instructions


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"time_limit": -5}, "time_limit must be a number of seconds > 0, got -5"),
        ({"order": "random"}, "order must be one of ['counterbalanced', 'fixed'], got 'random'"),
        ({"treatments.1.helper": "clever"}, "treatments[1].helper must be one of"),
        ({"treatments.0.plan": "sneaky"}, "treatments[0].plan must be one of"),
        ({"layout": "nowhere"}, "layout is bad"),
        ({"questionnaire": "mine"}, "questionnaire must be 'paper'"),
        ({"time_limt": 30}, "has an unknown key 'time_limt'; did you mean 'time_limit'?"),
        ({"welcome": None}, "is missing the key 'welcome'"),
        ({"demos": [{"title": "waits", "person": "rigid_plan", "helper": "idle"}]}, "does not deliver a soup"),
    ],
)
def test_bad_protocol_values_are_refused_naming_them_before_any_server(tmp_path, changes, message, refused_before_any_server):
    refused_before_any_server(write_protocol("team_cooperation", tmp_path, changes, name="team_ci"), message)


def test_a_participants_folder_is_never_overwritten_and_orders_alternate(tmp_path):
    protocol = load_protocol("team_cooperation")
    first = enroll(protocol, "P01", tmp_path)
    (first.folder / "journal.jsonl").write_text('{"event": "session"}\n')
    before = {p.name: p.read_bytes() for p in first.folder.iterdir()}
    with pytest.raises(ParticipantError, match="'P01' of study 'team_cooperation' already has a folder"):
        enroll(protocol, "P01", tmp_path)
    with pytest.raises(SystemExit, match="already has a folder"):
        study_main(["run", "team_cooperation", "--participant", "P01", "--root", str(tmp_path)])
    assert {p.name: p.read_bytes() for p in first.folder.iterdir()} == before
    with pytest.raises(ParticipantError, match="a participant id is letters"):
        enroll(protocol, "../P02", tmp_path)
    second = enroll(protocol, "P02", tmp_path)
    assert (first.order, second.order) == (("adaptive", "rigid"), ("rigid", "adaptive"))
    assert first.token != second.token and len(second.token) >= 16
    assert json.loads((second.folder / "participant.json").read_text())["protocol_sha256"] == protocol.sha256


def _call(server, method, path, body=None, token=True):
    headers = {"Content-Type": "application/json"} | ({"X-Token": server.server.token} if token else {})
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(server.url.split("/?")[0] + path, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=10) as reply:
            return reply.status, dict(reply.headers), reply.read()
    except urllib.error.HTTPError as error:
        return error.code, dict(error.headers), error.read()


def test_the_server_guards_the_page_and_journals_before_it_replies(tmp_path):
    protocol = load_protocol("team_cooperation")
    participant = enroll(protocol, "P01", tmp_path)
    with StudyServer(protocol, participant) as server:
        assert server.url.startswith("http://127.0.0.1:") and server.url.endswith(f"/?token={participant.token}")
        assert _call(server, "GET", "/api/state", token=False)[0] == 403
        status, headers, page = _call(server, "GET", "/")
        assert status == 200 and b"study.html" not in page and b"__NONCE__" not in page
        csp = headers["Content-Security-Policy"]
        assert "default-src 'none'" in csp and "script-src 'nonce-" in csp and "frame-ancestors 'none'" in csp
        # the shared head, style, script and end page are inlined, each script and style under the nonce
        nonce = re.search(r"'nonce-([^']+)'", csp)[1].encode()
        assert b"__INCLUDE" not in page and b"const studyPage" in page and b'id="page-done"' in page
        assert page.count(b'nonce="' + nonce + b'"') == page.count(b"<script") + page.count(b"<style") == 4
        assert _call(server, "GET", "/api/state")[0] == 200
        status, _, body = _call(server, "POST", "/api/next", {"index": 0})
        assert status == 409 and b"consent" in body  # no consent, no study
        assert _call(server, "POST", "/api/next", {"index": 0, "consent": True})[0] == 200
        for index in (1, 2, 3):
            assert _call(server, "POST", "/api/next", {"index": index})[0] == 200
        state = json.loads(_call(server, "GET", "/api/state")[2])
        assert (state["page"], state["game"]["name"], state["game"]["status"]) == ("treatment", "adaptive", "brief")
        status, _, body = _call(server, "POST", "/api/action", {"game": "adaptive", "step": 0, "action": 4})
        assert status == 409 and b"not started" in body
        assert _call(server, "POST", "/api/start", {"game": "adaptive"})[0] == 200
        status, _, body = _call(server, "POST", "/api/action", {"game": "adaptive", "step": 0, "action": 7})
        assert status == 409 and b"action must be an integer in [0, 5], got 7" in body
        assert _call(server, "POST", "/api/action", {"game": "adaptive", "step": 0, "action": 5})[0] == 200
        last = read_journal(participant.journal)[-1]  # on disk when the reply came
        assert (last["event"], last["step"], last["action"]) == ("action", 1, "interact")
        status, _, body = _call(server, "POST", "/api/next", {"index": 4})
        assert status == 409 and b"not over yet" in body
    events = [r["event"] for r in read_journal(participant.journal)]
    assert events == ["session", "page", "consent", "page", "page", "page", "page", "game_start", "action"]


def test_a_page_inlines_the_files_it_includes_and_refuses_an_include_loop(tmp_path, monkeypatch):
    static = tmp_path / "pages_ci" / "static"
    static.mkdir(parents=True)
    (static.parent / "__init__.py").write_text("")
    (static / "page.html").write_text('<p>__INCLUDE(head.html)__</p><style nonce="__NONCE__">__INCLUDE(a.css)__</style>\n')
    (static / "head.html").write_text("<b>__INCLUDE(a.css)__</b>\n")
    (static / "a.css").write_text("p { color: red; }\n")
    (static / "loop.html").write_text("__INCLUDE(back.html)__")
    (static / "back.html").write_text("__INCLUDE(loop.html)__")
    monkeypatch.syspath_prepend(str(tmp_path))
    page = page_template("pages_ci", "static/page.html")
    expected = '<p><b>p { color: red; }</b></p><style nonce="N1">p { color: red; }</style>\n'
    assert page("N1") == expected.encode() and page("N2") == expected.replace("N1", "N2").encode()
    with pytest.raises(
        ValueError, match=r"pages_ci:static/loop.html includes 'loop.html' within itself \(loop.html < back.html\)"
    ):
        page_template("pages_ci", "static/loop.html")("N")


def test_metrics_come_from_the_journals_times(tmp_path):
    def at(seconds):
        return f"2026-01-01T00:00:{seconds:06.3f}+00:00"

    journal = tmp_path / "journal.jsonl"
    records = [
        {"event": "session", "participant": "P09", "order": ["rigid", "adaptive"], "time": at(0)},
        {"event": "page", "page": "treatment", "treatment": "rigid", "time": at(1)},
        {"event": "game_start", "game": "rigid", "time": at(4)},  # 3 s of reading
        {"event": "action", "game": "rigid", "step": 1, "score": 0, "time": at(5)},
        {"event": "action", "game": "rigid", "step": 2, "score": 0, "time": at(7)},
        {"event": "action", "game": "rigid", "step": 3, "score": 20, "time": at(10)},
        {
            "event": "game_end",
            "game": "rigid",
            "reason": "delivered",
            "task_success": True,
            "adaptation_success": True,
            "time": at(10),
        },
        {"event": "page", "page": "treatment", "treatment": "adaptive", "time": at(12)},
        {"event": "game_start", "game": "adaptive", "time": at(12.5)},
        {"event": "action", "game": "adaptive", "step": 1, "score": 0, "time": at(13.5)},
    ]
    journal.write_text("".join(json.dumps(r) + "\n" for r in records) + '{"event": "act')  # a torn last line
    rigid, adaptive = participant_metrics(journal)
    assert (rigid.participant, rigid.game, rigid.round, rigid.finished, rigid.task_success) == ("P09", "rigid", 1, True, True)
    assert rigid.total_time == pytest.approx(5.0)  # first to last action
    assert rigid.active_session_time == pytest.approx(6.0)  # entry to end, less the 3 s of instructions
    assert rigid.instruction_time == pytest.approx(3.0)
    assert rigid.mean_time_to_next_action == pytest.approx(2.0)  # 1, 2, 3 s
    assert (rigid.actions, rigid.steps, rigid.score) == (3, 3, 20.0)
    assert (adaptive.round, adaptive.finished, adaptive.task_success, adaptive.end_reason) == (2, False, False, None)
    assert adaptive.active_session_time == pytest.approx(1.0)  # left the page: to its last record
    assert adaptive.total_time == 0.0 and adaptive.mean_time_to_next_action == pytest.approx(1.0)


def test_paired_tests_are_scipys():
    from scipy import stats

    a, b = [81.0, 70.0, 95.0, 60.0], [112.0, 90.0, 100.0, 85.0]
    tests = paired_tests(a, b)
    assert tests["t_p"] == pytest.approx(stats.ttest_rel(a, b).pvalue)
    assert tests["wilcoxon_p"] == pytest.approx(stats.wilcoxon(a, b).pvalue)
    assert tests["mean_difference"] == pytest.approx(-20.25)
    assert paired_tests([1.0], [2.0])["t"] is None and paired_tests([1.0, 2.0], [1.0, 2.0])["wilcoxon_p"] is None


# ---------------------------------------------------------------------- two participants in real browsers
#: The page's state as a simulated participant reads it: the page, the game, the highlighted action.
VIEW = (
    "const view = () => { const b = document.body.dataset; const s = document.querySelector('#actions button.suggested');"
    "return {page: b.page || '', index: b.index || '', game: b.game || '', status: b.status || '',"
    " step: b.step || '', highlighted: s ? Number(s.dataset.action) : null,"
    " color: s ? getComputedStyle(s).borderTopColor : null,"
    " playing: !document.getElementById('game-play').classList.contains('hidden')}; };"
)
THINK = 0.12  # the own-strategy participant's seconds before each key
ANSWERS = {"P01": {"relative": 2, "frustration": 1}, "P02": {"relative": 5, "frustration": 4}}


class Participant:
    """A simulated participant at a real browser: reads the page, presses keys, clicks buttons.

    :param browser: the test's Chromium or Firefox wrapper.
    :param follows_plan: press the highlighted action when there is one (and otherwise act as a
        person who adapts to the helper); else act on their own strategy, ignoring the highlight.
    :param think: seconds before each key press.
    :param keys: the key for each action.
    """

    def __init__(self, browser, follows_plan: bool, think: float, keys: list[str]):
        self.browser, self.follows_plan, self.think, self.keys = browser, follows_plan, think, keys
        self.log: list[dict] = []  # per key: the step, the highlighted action, the action taken

    def view(self) -> dict:
        return self.browser.script(VIEW + "return view();")

    def next_view(self, step: int) -> dict:
        """One call: the page's view once it shows another step than ``step``, or the game is over."""
        script = VIEW + (
            "const done = arguments[arguments.length - 1], step = String(arguments[0]);"
            "const check = () => { const v = view();"
            " if (v.step !== step || v.status !== 'play') done(v); else setTimeout(check, 5); };"
            "check();"
        )
        if self.browser.name == "chromium":
            return self.browser.driver.execute_async_script(script, step)
        return self.browser.driver.execute_async_script(script, script_args=[step])

    def until(self, predicate, what: str, seconds: float = 30.0) -> dict:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            view = self.view()
            if predicate(view):
                return view
            time.sleep(0.01)
        raise AssertionError(f"{self.browser.name}: timed out waiting for {what}; the page shows {self.view()}")

    def on_page(self, page: str, index: int) -> dict:
        return self.until(lambda v: v["page"] == page and v["index"] == str(index), f"page {index} ({page})")

    def click(self, element_id: str) -> None:
        self.browser.element(element_id).click()

    def play(self, protocol, name: str) -> None:
        """Start the game and play it to its end, a key per step."""
        treatment = protocol.treatment(name)
        mirror = TeamKitchenEnv(protocol.layout, helper=treatment.helper)  # the same game, seed and helper
        mirror.reset(seed=treatment.seed)
        person = ReactivePerson(adapt=self.follows_plan)
        self.click("btn-start")
        view = self.until(lambda v: v["game"] == name and v["status"] == "play" and v["playing"], f"game {name}")
        body = self.browser.body()
        while view["status"] == "play":
            step = int(view["step"])
            assert step == mirror.steps, (name, step, mirror.steps)
            expected = None if treatment.plan is None else suggested_action(mirror, PERSON_PLANS[treatment.plan])
            assert view["highlighted"] == expected, (name, step, view)
            if expected is not None:
                assert view["color"] in ("rgb(221, 0, 0)", "rgb(221,0,0)"), view["color"]  # red, as the paper says
            action = view["highlighted"] if self.follows_plan and view["highlighted"] is not None else person.act(mirror)
            time.sleep(self.think)
            body.send_keys(self.keys[action])
            mirror.step(action)
            self.log.append({"game": name, "step": step, "highlighted": view["highlighted"], "action": action})
            view = self.next_view(step)
        assert view["status"] == "over"

    def run(self, protocol, url: str, order: tuple[str, ...], answers: dict[str, int]) -> None:
        b = self.browser
        b.open(url)
        self.on_page("welcome", 0)
        assert not b.element("btn-welcome").is_enabled()  # consent first
        assert "voluntary" in b.text("welcome-text")
        self.click("consent")
        self.click("btn-welcome")
        self.on_page("instructions", 1)
        assert b.script("return document.querySelectorAll('#legend tr').length") >= 10  # tiles, items, agents
        self.click("btn-instructions")
        self.on_page("demos", 2)
        assert b.script("return document.querySelectorAll('#demo-list button').length") == len(protocol.demos)
        self.click("demo-1")  # the second example replays from its first frame
        self.until(  # drawn from the env's frames, on the page's canvas
            lambda v: b.script("return document.getElementById('demo-canvas').dataset.demo === '1'"), "demo 2 to play", 60
        )
        self.click("btn-demos")
        self.on_page("practice", 3)
        self.click("btn-start")
        self.until(lambda v: v["status"] == "play" and v["playing"], "the practice")
        self.browser.body().send_keys(self.keys[4])  # stay; then the practice's short time limit ends it
        self.until(lambda v: v["status"] == "over", "the practice's time limit", 15)
        assert "Time is up" in b.text("game-message")
        self.click("btn-game-next")
        for i, name in enumerate(order):
            self.on_page("treatment", 4 + i)
            assert b.text("progress") == f"Page 5 of 6: game {i + 1} of 2"
            self.play(protocol, name)
            assert "The soup is delivered" in b.text("game-message")
            self.click("btn-game-next")
        self.on_page("questionnaire", 6)
        self.click("btn-answers")  # nothing ticked: refused on the page
        assert b.text("error").startswith("Please answer questions 1, 2,")
        for q in protocol.questionnaire:
            value = answers["relative" if q.treatment is None else "frustration"]
            self.click(f"q-{q.id}-{value}")
        self.click("btn-answers")
        self.on_page("done", 7)


def test_two_simulated_participants_run_the_study_in_chromium_and_firefox_and_the_report_holds_every_metric(tmp_path, capsys):
    path = write_protocol(
        "team_cooperation", tmp_path, {"time_limit": 60, "practice": {"helper": "idle", "time_limit": 1.5}}, name="team_ci"
    )
    protocol = load_protocol(path)
    root = tmp_path / "studies"
    study = root / protocol.name
    people = {"P01": (True, 0.0, _chromium, None), "P02": (False, THINK, _firefox, tmp_path / "firefox-profile")}
    errors: list[BaseException] = []
    logs: dict[str, list[dict]] = {}

    def one(pid: str, port: int) -> None:
        follows, think, make, profile = people[pid]
        browsers = make() if profile is None else make(profile)
        try:
            browser = next(browsers)
            from selenium.webdriver.common.keys import Keys

            keys = (
                [Keys.ARROW_UP, Keys.ARROW_DOWN, Keys.ARROW_LEFT, Keys.ARROW_RIGHT, "q", Keys.SPACE]
                if browser.name == "chromium"
                else ["w", "s", "a", "d", "q", "e"]
            )
            record = json.loads((study / pid / "participant.json").read_text())
            participant = Participant(browser, follows, think, keys)
            logs[pid] = participant.log
            participant.run(protocol, f"http://127.0.0.1:{port}/?token={record['token']}", tuple(record["order"]), answers(pid))
        except BaseException as error:  # re-raised in the test's thread
            errors.append(error)
        finally:
            browsers.close()

    def answers(pid):
        return ANSWERS[pid]

    servers, drivers = [], []
    for pid in people:  # P01 enrolled first (Case 1 first), then P02 (Case 2 first)
        port = free_port()
        argv = ["study", "run", str(path), "--participant", pid, "--root", str(root), "--port", str(port)]
        servers.append(threading.Thread(target=cli_main, args=(argv,), daemon=True))
        servers[-1].start()
        deadline = time.monotonic() + 30
        while not (study / pid / "journal.jsonl").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        drivers.append(threading.Thread(target=one, args=(pid, port)))
        drivers[-1].start()
    for thread in drivers + servers:
        thread.join(120)
    assert not errors, errors
    assert not any(t.is_alive() for t in servers)  # each `study run` returned at the end page
    out = capsys.readouterr().out
    assert "Participant P01 (adaptive then rigid): open http://127.0.0.1:" in out
    assert "Participant P02 (rigid then adaptive): open http://127.0.0.1:" in out

    # every page transition and action is in each journal, with its time, in the appendix's order
    for pid, order in (("P01", ["adaptive", "rigid"]), ("P02", ["rigid", "adaptive"])):
        journal = read_journal(study / pid / "journal.jsonl")
        pages = [r for r in journal if r["event"] == "page"]
        assert [p["page"] for p in pages] == [*PAGES[:5], "treatment", "questionnaire", "done"]
        assert [p.get("treatment") for p in pages if p["page"] == "treatment"] == order
        assert [r["event"] for r in journal].count("consent") == 1
        assert 1 in [r["demo"] for r in journal if r["event"] == "demo"]  # the replay clicked
        actions = [r for r in journal if r["event"] == "action" and r["game"] != "practice"]
        assert [(r["game"], r["step"] - 1, ACTIONS.index(r["action"])) for r in actions] == [
            (x["game"], x["step"], x["action"]) for x in logs[pid]
        ]
        assert all(r["time"].endswith("+00:00") for r in journal)
    p01_rigid = [x for x in logs["P01"] if x["game"] == "rigid"]
    assert all(x["action"] == x["highlighted"] for x in p01_rigid)  # the follower pressed the highlight
    assert sum(x["action"] != x["highlighted"] for x in logs["P02"] if x["game"] == "rigid") > 0  # P02 did not

    cli_main(["study", "report", str(path), "--root", str(root)])
    report = json.loads((study / "report" / "report.json").read_text())
    games = {(g["participant"], g["game"]): g for g in report["games"]}
    rigid_follower = games["P01", "rigid"]
    assert rigid_follower["task_success"] and rigid_follower["adaptation_success"]
    assert rigid_follower["steps"] == len(p01_rigid) == 26
    assert games["P02", "rigid"]["task_success"] and not games["P02", "rigid"]["adaptation_success"]
    assert games["P01", "practice"]["end_reason"] == "time_limit"
    for game in ("adaptive", "rigid"):
        own = games["P02", game]
        assert own["finished"] and own["end_reason"] == "delivered"
        gaps = _gaps(read_journal(study / "P02" / "journal.jsonl"), game)
        assert min(gaps) >= THINK  # each key came after its think time
        assert THINK <= own["mean_time_to_next_action"] <= THINK + 0.25, own
        assert own["total_time"] == pytest.approx(sum(gaps[1:]), abs=0.01)
        assert own["active_session_time"] >= own["total_time"] + THINK
        assert own["actions"] * THINK <= own["active_session_time"] <= own["actions"] * (THINK + 0.25) + 1
    rows = {t["treatment"]: t for t in report["treatments"]}
    assert rows["rigid"]["task_success_rate"] == 1.0 and rows["rigid"]["adaptation_success_rate"] == 0.5
    for row in rows.values():
        for metric in ("total_time", "active_session_time", "mean_time_to_next_action"):
            assert {f"{metric}_{s}" for s in ("mean", "sd", "median")} <= set(row) and row[f"{metric}_mean"] > 0
    assert [t["metric"] for t in report["tests"]] == ["total_time", "active_session_time", "mean_time_to_next_action"]
    assert all(t["n"] == 2 and t["t_p"] is not None and t["wilcoxon_p"] is not None for t in report["tests"])
    assert len(report["questionnaire"]) == 16
    relative = [q for q in report["questionnaire"] if q["scale"] == "1-7"]
    assert all(q["mean"] == 3.5 and q["median"] == 3.5 and q["sd"] == pytest.approx(2.1213, abs=1e-3) for q in relative)
    assert all(q["mean"] == 2.5 for q in report["questionnaire"] if q["scale"] == "1-5")
    markdown = (study / "report" / "report.md").read_text()
    assert "| Cognitive Load | Relative Mental Demand | Completing the overall task | 3.50 | 2.12 | 3.50 |" in markdown
    for name in ("time_metrics.png", "questionnaire.png", "games.csv", "treatments.csv", "tests.csv", "questionnaire.csv"):
        assert (study / "report" / name).stat().st_size > 0, name
    assert (study / "report" / "time_metrics.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _gaps(journal: list[dict], game: str) -> list[float]:
    from datetime import datetime

    times = [
        datetime.fromisoformat(r["time"]).timestamp()
        for r in journal
        if r.get("game") == game and r["event"] in ("game_start", "action")
    ]
    return [b - a for a, b in itertools.pairwise(times)]


def test_the_notebook_draws_the_report_from_the_shipped_example(run_notebook):
    outputs = run_notebook("team_cooperation_study.ipynb")
    assert "6 participants: P01, P02, P03, P04, P05, P06" in outputs[0]["text"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 3
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    for text in (
        "task_success_rate",
        "Active Session Time (s)",
        "wilcoxon_p",
        "Relative Mental Demand",
        "Frustration - Adaptive case",
    ):
        assert text in html, text


def test_the_guide_page_shows_each_of_the_six_pages_and_is_in_the_toctree():
    docs = Path(__file__).parents[1] / "docs"
    page = (docs / "guide" / "team_study.md").read_text()
    shots = sorted((docs / "_static" / "study").glob("*.png"))
    assert {int(p.name[0]) for p in shots} == {1, 2, 3, 4, 5, 6}, shots
    for shot in shots:
        assert f"../_static/study/{shot.name}" in page, shot.name
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size < 200_000
    assert "Consent and ethics approval are the study owner's" in page
    assert "guide/team_study" in (docs / "index.md").read_text()
    assert "study" in (docs / "api" / "index.md").read_text().split("```{toctree}")[1]
