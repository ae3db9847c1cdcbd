"""WebTeacher: scene replay, the labelling server, and a person's clicks in headless Chromium and Firefox."""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import re
import shutil
import subprocess
import threading
import time
import urllib.parse
import warnings

import gymnasium as gym
import numpy as np
import pytest

from sb3_teampref import DOMAINS, PreferenceDataset, TeamPbrlSAC
from sb3_teampref.data.preferences import SegmentPairs
from sb3_teampref.envs.replay import HighwayReplay, make_render_env, make_scene_replay
from sb3_teampref.envs.team_colors import AI_COLOR, BODY_COLOR, HUMAN_COLOR, paint_highway_team, team_legend
from sb3_teampref.feedback import WebTeacher, make_teacher, read_journal
from sb3_teampref.feedback.web import MAX_BODY_BYTES
from sb3_teampref.study.browsers import Browser, BrowserNotFoundError, headless_chromium
from sb3_teampref.zoo.config import ZooConfigError, check_entry

FIREFOX = shutil.which("firefox-esr") or shutil.which("firefox")
#: A quiet test profile for Firefox: Marionette on a free port (Firefox writes it to the
#: profile's ``MarionetteActivePort``), no first-run page, nothing sent over the network.
FIREFOX_PREFS = {
    "marionette.port": 0,
    "browser.shell.checkDefaultBrowser": False,
    "browser.startup.homepage_override.mstone": "ignore",
    "browser.aboutwelcome.enabled": False,
    "datareporting.policy.dataSubmissionEnabled": False,
    "toolkit.telemetry.reportingpolicy.firstRun": False,
    "app.update.disabledForTesting": True,
    "network.captive-portal-service.enabled": False,
    "network.connectivity-service.enabled": False,
    "browser.safebrowsing.update.enabled": False,
    "extensions.update.enabled": False,
}
#: One small session: 4 queries of 10 steps at step 30; training ends at step 40.
WEB_SCHEDULE = dict(
    learning_starts=30,
    unsupervised_steps=0,
    segment_length=10,
    queries_per_session=4,
    max_labels=4,
    feedback_freq=10_000,
    buffer_size=1000,
    batch_size=32,
    reward_epochs=2,
    reset_critic_updates=1,
    seed=0,
)


class Learner(threading.Thread):
    """``model.learn(steps)`` in a thread; its exception, if any, is kept for the test."""

    def __init__(self, model: TeamPbrlSAC, steps: int = 40):
        super().__init__(daemon=True)
        self.model, self.steps, self.error = model, steps, None

    def run(self) -> None:
        try:
            self.model.learn(self.steps)
        except BaseException as error:  # reported by the test
            self.error = error


def train_with_web_teacher(labels_dir, timeout, **kwargs):
    """A WebTeacher and a TeamPbrlSAC that learns with it in a thread, up to its one session."""
    teacher = WebTeacher(timeout=timeout, labels_dir=labels_dir)
    model = TeamPbrlSAC("MAHalfCheetah-v0", teacher=teacher, **WEB_SCHEDULE, **kwargs)
    learner = Learner(model)
    learner.start()
    return teacher, model, learner


def request(teacher, method, path, body=None, headers=None, token=True):
    """(status, headers, body) of one request to the teacher's server."""
    if token is True:
        path += ("&" if "?" in path else "?") + "token=" + teacher.token
    connection = http.client.HTTPConnection("127.0.0.1", teacher.port, timeout=10)
    try:
        connection.request(method, path, body=body, headers=headers or {})
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


def post_label(teacher, payload, **kwargs):
    body = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
    headers = {"Content-Type": "application/json", **kwargs.pop("headers", {})}
    return request(teacher, "POST", "/api/label", body=body, headers=headers, **kwargs)


def state_of(teacher):
    status, _, body = request(teacher, "GET", "/api/state")
    assert status == 200
    return json.loads(body)


def wait_for(predicate, seconds=60.0, what="a condition"):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


# ---------------------------------------------------------------------- replay
@pytest.mark.parametrize("env_id", ["MAHalfCheetah-v0", "MAHopper-v0", "MAWalker-v0", "MAAnt-v0", "MASwimmer-v0"])
def test_recorded_mujoco_scene_and_observation_give_back_the_exact_qpos(env_id):
    env = gym.make(env_id)
    size = env.get_wrapper_attr("record_render_states")()
    base = env.get_wrapper_attr("env").unwrapped
    assert size == base.observation_structure["skipped_qpos"]  # only what the observation leaves out
    obs, _ = env.reset(seed=1)
    nq = base.model.nq
    for _ in range(30):
        qpos_before = base.data.qpos.copy()
        next_obs, *_, info = env.step(env.action_space.sample())
        row = np.concatenate([info["render_state"], obs])  # as the buffer stores it
        assert row.dtype == np.float64 and np.array_equal(row[:nq], qpos_before)
        obs = next_obs
    env.close()


@pytest.mark.filterwarnings("ignore:TeamPbrlSAC.learn")
def test_the_buffer_keeps_scenes_beside_raw_observations_and_surf_centres_cut_them():
    model = TeamPbrlSAC("MAHalfCheetah-v0", **{**WEB_SCHEDULE, "learning_starts": 60, "unsupervised_steps": 1000})
    assert model.replay_buffer.render_states is None  # nothing is recorded without a web teacher
    model.get_env().env_method("record_render_states", True)
    model.learn(60)
    buffer = model.replay_buffer
    assert buffer.render_states.shape == (1000, 1, 1) and not np.isnan(buffer.render_states[:60]).any()
    pairs = buffer.sample_segment_pairs(3, 10, np.random.default_rng(0), margin=2)
    assert pairs.render_states.shape == (3, 2, 14, 1 + 17)
    steps, envs = pairs.buffer_indices[..., 0], pairs.buffer_indices[..., 1]
    np.testing.assert_array_equal(pairs.render_states[:, :, 0, 1:], buffer.observations[steps, envs])  # float64, exact
    centre = pairs.centre()
    np.testing.assert_array_equal(centre.render_states, pairs.render_states[:, :, 2:12])
    np.testing.assert_array_equal(pairs[[1]].render_states, pairs.render_states[[1]])


def test_highway_replay_draws_each_stored_step_pixel_for_pixel():
    live = make_render_env("MAHighwayRight-v0")
    replay_env = make_render_env("MAHighwayRight-v0")
    recorder, replay = HighwayReplay(live), make_scene_replay(replay_env)
    assert recorder.size == replay.size == 10 + 4 * live.config["vehicles_count"]
    live.reset(seed=3)
    rng = np.random.default_rng(0)
    rows, frames = [], []
    for _ in range(25):
        rows.append(recorder.capture())
        paint_highway_team(live.human_vehicle, live.ai_vehicle)  # the replay paints the team's cars
        frames.append(live.render().copy())
        live.step(rng.uniform(-0.3, 0.3, 4))
    drawn = replay.draw_segment(np.stack(rows))
    assert drawn.shape == (25, 120, 480, 3)
    assert team_pixels(drawn[0], HUMAN_COLOR).sum() > 30 and team_pixels(drawn[0], AI_COLOR).sum() > 30  # both cars
    for step, (expected, got) in enumerate(zip(frames, drawn, strict=True)):
        assert np.array_equal(expected, got), f"step {step} differs"
    live.close()
    replay_env.close()


def test_mujoco_replay_draws_the_cheetah_through_the_tracking_camera():
    env = make_render_env("MAHalfCheetah-v0", frame_size=(160, 120))
    replay = make_scene_replay(env)
    assert replay.fps == 20.0  # HalfCheetah's dt is 0.05 s
    rows = np.array([np.concatenate([[x], env.init_qpos[1:], np.zeros(9)]) for x in (0.0, 30.0)])
    frames = replay.draw_segment(rows)
    assert frames.shape == (2, 120, 160, 3)
    for frame in frames:  # the cheetah's tan geoms near the centre, 30 m apart alike
        r, g, b = (frame[..., i].astype(int) for i in range(3))
        _, xs = np.nonzero((r > b + 40) & (g > b + 10))
        assert len(xs) > 50 and abs(xs.mean() / 160 - 0.5) < 0.15
    with pytest.raises(ValueError, match="no recorded render state"):
        replay.draw_segment(np.full((1, 26), np.nan))
    env.close()


# ---------------------------------------------------------------------- the team's colours
def team_pixels(frame, color, tolerance=12.0):
    """Pixels of ``frame`` (H, W, 3) in the hue of ``color``, saturated and lit (shading keeps the hue)."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(np.asarray(frame, dtype=np.float64)[..., :3] / 255.0)
    hue = rgb_to_hsv(np.array(color, dtype=np.float64) / 255.0)[0]
    distance = np.abs(hsv[..., 0] - hue)
    distance = 360.0 * np.minimum(distance, 1.0 - distance)
    return (distance < tolerance) & (hsv[..., 1] > 0.45) & (hsv[..., 2] > 0.25)


#: The paper's table 4 by hand: the bodies each side's joints move (the code derives them from the split).
TEAM_BODIES = {
    "MAWalker-v0": ({"thigh", "leg", "foot"}, {"thigh_left", "leg_left", "foot_left"}),
    "MAHopper-v0": ({"thigh"}, {"leg", "foot"}),
    "MAHalfCheetah-v0": ({"fthigh", "fshin", "ffoot"}, {"bthigh", "bshin", "bfoot"}),
    "MASwimmer-v0": ({"mid"}, {"back"}),
    "MAAnt-v0": ({"aux_4", "aux_1"}, {"aux_2", "aux_3"}),  # each hip body and the (unnamed) ankle body in it
}


@pytest.mark.parametrize("env_id", list(TEAM_BODIES))
def test_the_render_env_paints_the_human_s_bodies_orange_and_the_ai_s_purple(env_id):
    import mujoco

    env = make_render_env(env_id, frame_size=(64, 48))
    model = env.model
    plain = make_render_env(env_id, frame_size=(64, 48), team_colors=False).model  # Gymnasium's own colours

    def name(body):
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)

    def side_of(body):  # a body named in the hand list, or inside one (Ant's ankles)
        while body:
            for side, names in zip(("human", "ai"), TEAM_BODIES[env_id], strict=True):
                if name(body) in names:
                    return side
            body = int(model.body_parentid[body])
        return "body"

    expected = {"human": np.array([*HUMAN_COLOR, 255]) / 255, "ai": np.array([*AI_COLOR, 255]) / 255}
    expected["body"] = np.array([*BODY_COLOR, 255]) / 255
    seen = set()
    for geom in range(model.ngeom):
        body = int(model.geom_bodyid[geom])
        if body == 0:  # the floor keeps its colour and material
            np.testing.assert_array_equal(model.geom_rgba[geom], plain.geom_rgba[geom])
            assert model.geom_matid[geom] == plain.geom_matid[geom]
            continue
        side = side_of(body)
        seen.add(side)
        np.testing.assert_allclose(model.geom_rgba[geom], expected[side], err_msg=f"{env_id} geom {geom} of body {name(body)}")
        assert model.geom_matid[geom] == -1
    assert seen == {"human", "ai", "body"}
    assert not np.array_equal(model.geom_rgba, plain.geom_rgba)
    env.close()


def test_the_walker_s_orange_pixels_are_its_right_leg_and_its_purple_ones_its_left():
    import mujoco

    env = make_render_env("MAWalker-v0", frame_size=(160, 120))
    replay = make_scene_replay(env)
    model = env.model
    qpos = env.init_qpos.copy()
    qpos[3], qpos[6] = -0.6, 0.6  # the right thigh forward, the left back: both legs in sight
    row = np.concatenate([qpos, np.zeros(9)])

    def leg_geoms(names):
        return [
            g for g in range(model.ngeom) if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) in names
        ]

    human, ai = (leg_geoms(names) for names in TEAM_BODIES["MAWalker-v0"])
    painted = model.geom_rgba.copy()

    def counts(hidden=()):  # (orange, purple) pixels with some geoms made invisible
        model.geom_rgba[:] = painted
        model.geom_rgba[list(hidden), 3] = 0.0
        frame = replay.draw(row)
        return int(team_pixels(frame, HUMAN_COLOR).sum()), int(team_pixels(frame, AI_COLOR).sum())

    orange, purple = counts()
    assert orange > 150 and purple > 150, (orange, purple)
    without_human = counts(human)
    assert without_human[0] < 0.02 * orange and without_human[1] >= 0.8 * purple, without_human
    without_ai = counts(ai)
    assert without_ai[1] < 0.02 * purple and without_ai[0] >= 0.8 * orange, without_ai
    env.close()


def test_the_legend_names_each_side_s_colour_and_parts():
    walker = team_legend("MAWalker-v0")
    assert walker["human"] == {"color": "#ff800e", "parts": ["thigh", "leg", "foot"]}
    assert walker["ai"] == {"color": "#8033cc", "parts": ["thigh left", "leg left", "foot left"]}
    assert walker["body"] == "#969696" and walker["crashed"] is None
    assert team_legend("MAHopper-v0")["human"]["parts"] == ["thigh"]
    highway = team_legend("MAHighwayRight-v0")
    assert highway["human"]["parts"] == ["the human car"] and highway["ai"]["parts"] == ["the AI car"]
    assert highway["body"] is None and highway["crashed"] == "#ff6464"
    assert "(orange)" in DOMAINS["MAHighwayRight-v0"].description and "(purple)" in DOMAINS["MAHighwayRight-v0"].description


# ---------------------------------------------------------------------- arguments
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"port": -1}, r"port must be an integer in \[0, 65535\]"),
        ({"port": 70000}, r"port must be an integer in \[0, 65535\]"),
        ({"port": True}, r"port must be an integer"),
        ({"timeout": 0}, r"timeout must be a number of seconds > 0"),
        ({"timeout": -5.0}, r"timeout must be a number of seconds > 0"),
        ({"timeout": float("nan")}, r"timeout must be a number of seconds > 0"),
        ({"timeout": "60"}, r"timeout must be a number of seconds > 0"),
        ({"token": "short"}, r"token must be at least 16 URL-safe characters.*5-character"),
        ({"token": "x" * 15 + "/"}, r"token must be at least 16 URL-safe characters"),
        ({"host": ""}, r"host must be a non-empty address"),
        ({"frame_size": (8, 8)}, r"frame_size must be \(width, height\)"),
        ({"jpeg_quality": 100}, r"jpeg_quality must be an integer in \[1, 95\]"),
        ({"repeat_pairs": -1}, r"repeat_pairs must be an integer >= 0, got -1"),
        ({"repeat_pairs": True}, r"repeat_pairs must be an integer >= 0, got True"),
    ],
)
def test_bad_web_teacher_arguments_fail_before_anything_starts(kwargs, message):
    threads = threading.active_count()
    with pytest.raises(ValueError, match=message):
        WebTeacher(**kwargs)
    assert threading.active_count() == threads  # no server was started


def test_web_preset_everywhere_teacher_names_are_taken(tmp_path):
    with pytest.raises(TypeError, match="unknown WebTeacher argument 'prot'; did you mean 'port'"):
        make_teacher("web", prot=8080)
    with pytest.raises(ValueError, match="timeout must be a number of seconds > 0"):
        TeamPbrlSAC("MAHalfCheetah-v0", teacher="web", teacher_kwargs={"timeout": 0})
    check_entry("MAHalfCheetah-v0", {"teacher": "web", "teacher_kwargs": {"timeout": 600, "labels_dir": "labels"}})
    with pytest.raises(ZooConfigError, match="unknown teacher 'webb'; did you mean 'web'"):
        check_entry("MAHalfCheetah-v0", {"teacher": "webb"})
    model = TeamPbrlSAC("MAHalfCheetah-v0", teacher="web", teacher_kwargs={"labels_dir": str(tmp_path)})
    teacher = model.teacher
    try:
        assert isinstance(teacher, WebTeacher) and teacher.labels_dir == tmp_path
        assert re.fullmatch(rf"http://127\.0\.0\.1:{teacher.port}/\?token=[A-Za-z0-9_-]{{32}}", teacher.url)
        with pytest.raises(OSError, match=f"cannot listen on 127.0.0.1:{teacher.port}"):
            WebTeacher(port=teacher.port)
        model.save(tmp_path / "model.zip")  # the server, token and journal are not saved
    finally:
        teacher.close()
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    assert isinstance(loaded.teacher, WebTeacher) and loaded.teacher.token != teacher.token


def test_a_non_domain_env_is_refused_when_learning_starts(tmp_path):
    from sb3_teampref import TeamEnv

    base = gym.make("HalfCheetah-v5")
    env = gym.wrappers.TimeLimit(TeamEnv(base.unwrapped, (3, 4, 5), (0, 1, 2), "halfcheetah_seed0"), 1000)
    with WebTeacher(labels_dir=tmp_path) as teacher:
        model = TeamPbrlSAC(env, teacher=teacher, **WEB_SCHEDULE)
        with pytest.raises(ValueError, match="WebTeacher replays segments in the team's own env"):
            model.learn(40)


def test_label_refuses_segments_it_cannot_draw_before_writing_anything(tmp_path):
    pairs = SegmentPairs(np.zeros((1, 2, 3, 17)), np.zeros((1, 2, 3, 6)), np.zeros((1, 2, 3)), np.zeros((1, 2, 2), dtype=int))
    with WebTeacher(labels_dir=tmp_path) as teacher:
        with pytest.raises(ValueError, match="needs the segments' recorded scenes"):
            teacher.label(pairs)  # not through TeamPbrlSAC: nothing was recorded
        teacher.env_id = "MAHalfCheetah-v0"
        pairs.render_states = np.concatenate([np.full((1, 2, 3, 1), np.nan), np.zeros((1, 2, 3, 17))], axis=-1)
        with pytest.raises(ValueError, match="no recorded render state"):
            teacher.label(pairs)  # steps stored before recording began
        assert list(tmp_path.iterdir()) == [] and state_of(teacher)["status"] == "idle"


# ---------------------------------------------------------------------- the server
def test_server_security_and_input_validation(tmp_path):
    teacher, model, learner = train_with_web_teacher(tmp_path, timeout=60)
    try:
        state = wait_for(lambda: (s := state_of(teacher))["status"] == "open" and s, what="the session")
        assert state["n"] == 4 and state["next"] == 0 and state["labels"] == [None] * 4
        assert state["description"] == DOMAINS["MAHalfCheetah-v0"].description
        # every path, with or without a wrong token: 403, and nothing else in the body
        for method, path in [("GET", "/"), ("GET", "/api/state"), ("GET", "/frames/0/0/0.jpg"), ("GET", "/setup.cfg")]:
            for token in (False, "?token=" + "A" * len(teacher.token)):
                status, _, body = request(teacher, method, path + (token or ""), token=False)
                assert status == 403 and b"token" in body
        assert post_label(teacher, {"session": 0, "query": 0, "label": 0}, token=False)[0] == 403
        # the page and the frames, with the token
        status, headers, page = request(teacher, "GET", "/")
        nonce = re.search(r"script-src 'nonce-([^']+)'", headers["Content-Security-Policy"]).group(1)
        assert status == 200 and f'<script nonce="{nonce}">'.encode() in page and b"http" not in page.split(b"<body>")[1]
        status, headers, strip = request(teacher, "GET", "/frames/0/3/1.jpg")
        assert status == 200 and headers["Content-Type"] == "image/jpeg" and strip[:2] == b"\xff\xd8"
        status, _, _ = request(teacher, "GET", "/api/state", token=False, headers={"X-Token": teacher.token})
        assert status == 200
        for path, expected in [("/frames/0/4/0.jpg", 404), ("/frames/1/0/0.jpg", 404), ("/frames/0/0/2.jpg", 404), ("/x", 404)]:
            assert request(teacher, "GET", path)[0] == expected, path
        assert request(teacher, "PUT", "/api/label")[0] == 405
        # labels: only 0, 0.5, 1 or "skip", for a shown query of the open session
        for payload, expected, message in [
            ({"session": 0, "query": 0, "label": 2}, 400, b"label must be 0"),
            ({"session": 0, "query": 0, "label": True}, 400, b"label must be 0"),
            ({"session": 0, "query": 0, "label": "0"}, 400, b"label must be 0"),
            ({"session": 0, "query": 0, "label": None}, 400, b"label must be 0"),
            ({"session": 0, "query": 4, "label": 0}, 400, b"query 4 is not a shown query"),
            ({"session": 0, "query": -1, "label": 0}, 400, b"query -1 is not a shown query"),
            ({"session": 0, "query": 1.0, "label": 0}, 400, b"query must be an integer"),
            ({"session": 1, "query": 0, "label": 0}, 409, b"not the current session"),
            ({"session": 0, "query": 0, "label": 0, "x": 1}, 400, b"a label request is"),
        ]:
            status, _, body = post_label(teacher, payload)
            assert (status, message in body) == (expected, True), (payload, body)
        assert post_label(teacher, b"{not json")[0] == 400
        assert post_label(teacher, b"x" * (MAX_BODY_BYTES + 1))[0] == 413
        assert post_label(teacher, {"session": 0, "query": 0, "label": 0}, headers={"Content-Type": "text/plain"})[0] == 415
        assert state_of(teacher)["labels"] == [None] * 4  # nothing above was taken
        # an answer is final: the same again is fine, another is refused
        for query, label in enumerate([1, 0.5, "skip", 0]):
            assert post_label(teacher, {"session": 0, "query": query, "label": label})[0] == 200
            if query == 0:
                assert post_label(teacher, {"session": 0, "query": 0, "label": 1})[0] == 200
                assert post_label(teacher, {"session": 0, "query": 0, "label": 0})[0] == 409
        learner.join(60)
        assert learner.error is None and not learner.is_alive()
        np.testing.assert_array_equal(model.preferences.labels, [1.0, 0.5, np.nan, 0.0])  # in query order
        assert post_label(teacher, {"session": 0, "query": 0, "label": 1})[:1] == (409,)  # closed
    finally:
        teacher.close()


def test_timeout_turns_unanswered_queries_into_skips(tmp_path):
    teacher, model, learner = train_with_web_teacher(tmp_path, timeout=4)
    try:
        wait_for(lambda: state_of(teacher)["status"] == "open", what="the session")
        assert post_label(teacher, {"session": 0, "query": 2, "label": 1})[0] == 200
        learner.join(60)
        assert learner.error is None
    finally:
        teacher.close()
    assert model.labels_queried == 4 and model.preferences.n_labelled == 1
    np.testing.assert_array_equal(model.preferences.labels, [np.nan, np.nan, 1.0, np.nan])
    records = read_journal(tmp_path)
    assert [r["event"] for r in records] == ["session", "label", "timeout"]
    assert records[2]["queries"] == [0, 1, 3] and records[2]["session"] == 0


def test_a_first_session_with_every_query_skipped_keeps_pre_training_and_asks_again():
    calls = []

    def nobody_then_left(queries):  # as a web teacher whose first session timed out unanswered
        calls.append(len(queries))
        return np.full(len(queries), np.nan if len(calls) == 1 else 0.0, dtype=np.float32)

    schedule = {**WEB_SCHEDULE, "learning_starts": 20, "unsupervised_steps": 10, "max_labels": 8, "feedback_freq": 10}
    model = TeamPbrlSAC("MAHalfCheetah-v0", teacher=nobody_then_left, **schedule)
    model.learn(35)
    assert calls == [4] and not model.feedback_started and model.next_feedback_step == 40
    assert model.replay_buffer.reward_source.uses_state_entropy and model.labels_queried == 4
    model.learn(10, reset_num_timesteps=False)
    assert calls == [4, 4] and model.feedback_started and model.preferences.n_labelled == 4
    np.testing.assert_array_equal(model.preferences.labels, [np.nan] * 4 + [0.0] * 4)
    assert not model.replay_buffer.reward_source.uses_state_entropy
    assert model.feedback_sessions == 2 and model.labels_left == 0


# ---------------------------------------------------------------------- a person in a browser
class Firefox(Browser):
    """Firefox through Mozilla's Marionette client (made by :func:`_firefox`)."""

    name = "firefox"

    def open(self, url: str) -> None:
        self.driver.navigate(url)

    def new_tab(self) -> None:
        old = self.driver.current_window_handle
        new = self.driver.open(type="tab", focus=True)["handle"]
        self.driver.close()  # the current window: the old tab
        self.driver.switch_to_window(new)
        assert self.driver.window_handles == [new] and new != old


def _missing(what: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{what} must be installed (.ci/run installs it)")
    pytest.skip(f"needs {what}")


def _chromium():
    """The package's headless Chromium; skipped (failed on CI) without Debian's chromium and chromium-driver."""
    with contextlib.ExitStack() as stack:
        try:
            browser = stack.enter_context(headless_chromium())
        except BrowserNotFoundError:
            _missing("Debian's chromium and chromium-driver")
        yield browser


def _firefox(profile):
    """Firefox without geckodriver: it speaks Marionette itself, and Mozilla's
    ``marionette_driver`` is the client (Debian has no geckodriver)."""
    if not FIREFOX:
        _missing("Debian's firefox-esr")
    with warnings.catch_warnings():  # mozrunner's Android emulator support, unused here, imports telnetlib
        warnings.filterwarnings("ignore", "'telnetlib' is deprecated", DeprecationWarning)
        from marionette_driver.errors import MarionetteException
        from marionette_driver.marionette import Marionette

    profile.mkdir()
    (profile / "user.js").write_text("".join(f"user_pref({json.dumps(k)}, {json.dumps(v)});\n" for k, v in FIREFOX_PREFS.items()))
    command = [FIREFOX, "--headless", "--marionette", "--no-remote", "--profile", str(profile), "--window-size=1000,700"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    driver = None
    try:
        port_file = profile / "MarionetteActivePort"

        def started():
            if process.poll() is not None:
                raise AssertionError(f"{FIREFOX} exited with {process.returncode} before Marionette listened")
            return port_file.exists() and port_file.read_text().strip()

        port = wait_for(started, 60.0, "Firefox's Marionette port")
        driver = Marionette(host="127.0.0.1", port=int(port))
        driver.start_session()
        yield Firefox(driver, (MarionetteException,))
    finally:
        if driver is not None and driver.session is not None:
            driver.delete_session()
        process.terminate()
        try:
            process.wait(15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(5)


@pytest.fixture(params=["chromium", "firefox"])
def browser(request, tmp_path):
    """Headless Chromium (selenium + Debian's chromium-driver) or Firefox (Marionette)."""
    if request.param == "chromium":
        yield from _chromium()
    else:
        yield from _firefox(tmp_path / "firefox-profile")


def label_in_browser(browser, tmp_path, answer, interrupt):
    """A whole session of 4 queries labelled in the page: ``answer(i)`` gives query i's answer
    (Left, Right, Equal, Skip in turn), ``interrupt(url)`` comes after the second; checks all."""
    teacher, model, learner = train_with_web_teacher(tmp_path / "web", timeout=120, preferences_path=str(tmp_path / "labels.npz"))

    def shows(query):  # "Query i of n", both segments loaded, the buttons live
        browser.until(
            lambda: (
                browser.text("progress") == f"Query {query + 1} of 4"
                and browser.body().get_attribute("data-query") == str(query)
                and browser.element("btn-left").is_enabled()
            ),
            f"query {query} on the page",
        )

    def answered():
        return [r["label"] for r in read_journal(tmp_path / "web") if r["event"] == "label"]

    try:
        browser.open(teacher.url)
        agent = browser.script("return navigator.userAgent")
        assert ("Firefox/" in agent, "Chrome/" in agent) == (browser.name == "firefox", browser.name == "chromium"), agent
        shows(0)
        assert browser.text("session") == "(session 0)"
        assert browser.text("task") == "Task: " + DOMAINS["MAHalfCheetah-v0"].description
        assert browser.script("return document.getElementById('left').width") == 320
        # the segments play: both canvases show a frame (every pixel drawn, not one colour), and the step moves on
        for side in ("left", "right"):
            drawn, colours = browser.script(
                f"const d = document.getElementById('{side}').getContext('2d').getImageData(0, 0, 320, 240).data;"
                "let opaque = 0; const seen = new Set();"
                "for (let i = 0; i < d.length; i += 4) {"
                "  opaque += d[i + 3] === 255; seen.add(d[i] * 65536 + d[i + 1] * 256 + d[i + 2]);"
                "}"
                "return [opaque, seen.size];"
            )
            assert drawn == 320 * 240 and colours > 50, (side, drawn, colours)
        first = browser.text("step")
        browser.until(lambda: browser.text("step") not in ("", first), "the segments to play")
        for query, expected in enumerate([0.0, 1.0, 0.5, "skip"]):
            answer(query)
            if query < 3:
                shows(query + 1)
                assert answered()[-1] == expected  # in the journal before the next query was shown
            if query == 1:
                interrupt(teacher.url)  # mid-session: nothing is lost, the page resumes at query 3
                shows(2)
                assert answered() == [0.0, 1.0]
        browser.until(lambda: browser.text("progress").startswith("Session 0 done: 4 of 4 queries answered"), "the end")
        learner.join(60)
        assert learner.error is None and not learner.is_alive()
        browser.open(teacher.url.split("?")[0])  # the page without its token
        assert "403 Forbidden" in browser.body().text
    finally:
        teacher.close()
    assert answered() == [0.0, 1.0, 0.5, "skip"]
    assert model.labels_queried == 4
    # exactly the labels clicked, in query order, the skip as NaN
    np.testing.assert_array_equal(model.preferences.labels, [0.0, 1.0, 0.5, np.nan])
    np.testing.assert_array_equal(PreferenceDataset.load(tmp_path / "labels.npz").labels, [0.0, 1.0, 0.5, np.nan])
    segments = np.load(tmp_path / "web" / read_journal(tmp_path / "web")[0]["segments"])
    np.testing.assert_array_equal(segments["observations"], model.preferences.observations)


def test_a_person_clicks_through_a_whole_session_and_reloads_midway(tmp_path, browser):
    buttons = ["btn-left", "btn-right", "btn-equal", "btn-skip"]
    label_in_browser(
        browser,
        tmp_path,
        answer=lambda query: browser.element(buttons[query]).click(),
        interrupt=lambda _: browser.reload(),
    )


def test_keys_1_2_3_0_answer_and_a_closed_tab_loses_nothing(tmp_path, browser):
    def reopen(url):  # close the tab, open the page in a new one
        browser.new_tab()
        browser.open(url)

    keys = ["1", "2", "3", "0"]
    label_in_browser(browser, tmp_path, answer=lambda query: browser.body().send_keys(keys[query]), interrupt=reopen)


def walker_pairs(n_pairs: int, steps: int) -> SegmentPairs:
    """Segment pairs of MAWalker-v0 whose scenes swing the legs (a new pose every step), as if recorded."""
    base = make_render_env("MAWalker-v0", frame_size=(16, 16), team_colors=False).init_qpos
    t = np.arange(steps) / steps
    rows = np.zeros((n_pairs, 2, steps, 9 + 9))  # qpos (9), then the rest of the observation (unused)
    for i in range(n_pairs):
        for side in (0, 1):
            swing = 0.3 * np.sin(2 * np.pi * (t + 0.25 * i + 0.5 * side))
            rows[i, side, :, :9] = base
            rows[i, side, :, 0] = 0.4 * t  # moving on
            rows[i, side, :, 3], rows[i, side, :, 6] = -0.5 - swing, 0.5 - swing  # the thighs apart: both legs in sight
    zeros = np.zeros((n_pairs, 2, steps))
    return SegmentPairs(
        zeros[..., None].repeat(17, -1), zeros[..., None].repeat(6, -1), zeros, np.zeros((n_pairs, 2, 2), int), 0, rows
    )


def canvas_png(browser, side: str) -> bytes:
    import base64

    url = browser.script(f"return document.getElementById('{side}').toDataURL('image/png')")
    return base64.b64decode(url.split(",", 1)[1])


def test_the_page_shows_the_team_s_colours_a_legend_replay_controls_and_a_query_timer(tmp_path, browser):
    import io

    from PIL import Image

    steps = 30
    teacher = WebTeacher(labels_dir=tmp_path / "web", frame_size=(200, 150), timeout=300)
    teacher.env_id = "MAWalker-v0"  # as attach() sets it; the session is labelled without training
    result = {}
    labeller = threading.Thread(target=lambda: result.update(labels=teacher.label(walker_pairs(2, steps))), daemon=True)
    labeller.start()
    data = lambda key: browser.body().get_attribute(f"data-{key}")  # noqa: E731
    try:
        browser.open(teacher.url)
        browser.until(lambda: data("query") == "0" and browser.element("btn-left").is_enabled(), "query 0 on the page")
        fps = state_of(teacher)["fps"]
        assert fps == 125.0  # Walker2d's dt: 4 x 0.002 s
        # the legend: each side's colour and parts, as the frames paint them
        assert browser.element("legend").is_displayed()
        assert browser.text("parts-human") == "thigh, leg, foot" and browser.text("parts-ai") == "thigh left, leg left, foot left"
        swatch = "return getComputedStyle(document.getElementById('swatch-{}')).backgroundColor"
        assert browser.script(swatch.format("human")) == "rgb({}, {}, {})".format(*HUMAN_COLOR)
        assert browser.script(swatch.format("ai")) == "rgb({}, {}, {})".format(*AI_COLOR)
        assert browser.script(swatch.format("body")) == "rgb({}, {}, {})".format(*BODY_COLOR)
        assert browser.element("key-body").is_displayed() and not browser.element("key-crashed").is_displayed()
        # the canvases show the human's leg orange and the AI's purple
        for side in ("left", "right"):
            frame = np.asarray(Image.open(io.BytesIO(canvas_png(browser, side))).convert("RGB"))
            assert frame.shape == (150, 200, 3)
            assert team_pixels(frame, HUMAN_COLOR).sum() > 40 and team_pixels(frame, AI_COLOR).sum() > 40, side
        # the timer counts the time on this query
        timer = lambda: re.fullmatch(r"Time on this query: (\d+):(\d\d)", browser.text("timer"))  # noqa: E731
        browser.until(lambda: timer() and int(timer()[2]) >= 2, "the timer at 2 s")
        first = int(timer()[1]) * 60 + int(timer()[2])
        time.sleep(2.2)
        assert int(timer()[1]) * 60 + int(timer()[2]) >= first + 2
        # pause: the frame stays, the picture too
        assert data("playing") == "true" and browser.text("btn-play") == "Pause"
        browser.element("btn-play").click()
        browser.until(lambda: data("playing") == "false", "the pause")
        assert browser.text("btn-play") == "Play"
        frame, played, picture = int(data("frame")), float(data("played")), canvas_png(browser, "left")
        time.sleep(1.0)
        assert (int(data("frame")), float(data("played"))) == (frame, played)
        assert canvas_png(browser, "left") == picture
        assert browser.text("step") == f"step {frame + 1} of {steps} (paused)"
        # one frame forward, two back: a new picture each time, the step text follows
        browser.element("btn-forward").click()
        browser.until(lambda: data("frame") == str((frame + 1) % steps), "one frame forward")
        assert (
            canvas_png(browser, "left") != picture
            and browser.text("step") == f"step {(frame + 1) % steps + 1} of {steps} (paused)"
        )
        browser.element("btn-back").click()
        browser.element("btn-back").click()
        browser.until(lambda: data("frame") == str((frame - 1) % steps), "two frames back")
        assert data("playing") == "false"

        def rate() -> float:  # frames played per second of the page's clock, over about a second
            read = "return [document.body.dataset.played, document.body.dataset.clock]"  # one animation frame's
            start = [float(v) for v in browser.script(read)]
            time.sleep(1.0)
            end = [float(v) for v in browser.script(read)]
            return (end[0] - start[0]) / (end[1] - start[1]) * 1000.0

        assert rate() == 0.0  # paused
        browser.element("btn-play").click()
        browser.until(lambda: data("playing") == "true", "playing again")
        assert rate() == pytest.approx(fps, rel=0.02)
        for speed in ("0.5", "0.25"):
            browser.element(f"speed-{speed}").click()
            browser.until(lambda s=speed: data("speed") == s, f"speed {speed}")
            assert browser.element(f"speed-{speed}").get_attribute("aria-pressed") == "true"
            assert browser.element("speed-1").get_attribute("aria-pressed") == "false"
            assert rate() == pytest.approx(fps * float(speed), rel=0.02)
        # the next query: the timer starts again, the replay plays, the speed stays; keys still answer
        browser.body().send_keys("1")
        browser.until(lambda: data("query") == "1" and browser.element("btn-left").is_enabled(), "query 1 on the page")
        assert timer() and int(timer()[1]) == 0 and int(timer()[2]) <= 3
        assert data("playing") == "true" and data("speed") == "0.25"
        browser.body().send_keys("2")
        labeller.join(60)
        assert not labeller.is_alive()
    finally:
        teacher.close()
    np.testing.assert_array_equal(result["labels"], [0.0, 1.0])


def test_a_request_without_the_token_gets_403_from_a_fresh_teacher(tmp_path):
    with WebTeacher(labels_dir=tmp_path) as teacher:
        query = urllib.parse.urlsplit(teacher.url).query
        assert query == f"token={teacher.token}"
        assert request(teacher, "GET", "/", token=False)[0] == 403
        assert request(teacher, "GET", "/?" + query, token=False)[0] == 200
        assert state_of(teacher)["status"] == "idle"
