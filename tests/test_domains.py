"""Every registered MuJoCo team domain: registration, action split, oracles, sanity band, PbRL."""

import json
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

from sb3_teampref import DOMAINS, TeamPbrlSAC
from sb3_teampref.evaluation import rollout_team_return, team_sanity_band
from sb3_teampref.humans import MLPActorHuman, oracle_path, oracle_provenance

MUJOCO_IDS = sorted(k for k, d in DOMAINS.items() if d.family == "mujoco")


def test_the_paper_five_mujoco_domains_are_registered():
    assert MUJOCO_IDS == ["MAAnt-v0", "MAHalfCheetah-v0", "MAHopper-v0", "MASwimmer-v0", "MAWalker-v0"]


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_env_passes_sb3_check_env(env_id):
    domain = DOMAINS[env_id]
    env = gym.make(env_id)
    base = gym.make(domain.base_env_id)
    assert env.action_space.shape == (len(domain.agent_dims),)
    assert env.observation_space == base.observation_space
    assert env.spec.max_episode_steps == 1000
    check_env(env)


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_split_matches_the_actuators_of_the_xml(env_id):
    domain = DOMAINS[env_id]
    model = gym.make(domain.base_env_id).unwrapped.model
    driven = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[i, 0]) for i in range(model.nu)]
    assert list(domain.actuator_names) == driven
    assert sorted(domain.human_dims + domain.agent_dims) == list(range(model.nu))


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_joint_action_reaches_the_base_env_in_its_own_order(env_id):
    domain = DOMAINS[env_id]
    marker = np.linspace(-0.9, -0.1, len(domain.human_dims)).astype(np.float32)
    env = gym.make(env_id, human_policies=lambda obs: marker)
    env.reset(seed=0)
    agent_action = np.linspace(0.1, 0.9, len(domain.agent_dims)).astype(np.float32)
    env.step(agent_action)
    ctrl = env.unwrapped.data.ctrl  # what MuJoCo actually applies, indexed by actuator
    np.testing.assert_allclose(ctrl[list(domain.human_dims)], marker, atol=1e-6)
    np.testing.assert_allclose(ctrl[list(domain.agent_dims)], agent_action, atol=1e-6)


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_shipped_oracles_load_with_provenance(env_id):
    domain = DOMAINS[env_id]
    obs_dim = gym.make(domain.base_env_id).observation_space.shape[0]
    for name in domain.oracles:
        human = MLPActorHuman(oracle_path(name), dims=domain.human_dims)
        assert human(np.zeros((5, obs_dim), np.float32)).shape == (5, len(domain.human_dims))
        record = oracle_provenance(name)
        assert record["env"] == domain.base_env_id
        assert record["eval_episodes"] == 10 and len(record["eval_returns"]) == 10
        assert {"command", "seed", "steps_trained", "eval_return_mean", "eval_return_std"} <= set(record)


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_expert_in_both_halves_matches_the_expert_alone(env_id):
    """A real 300-step rollout: the team of the expert's two halves is the expert."""
    domain = DOMAINS[env_id]
    expert = MLPActorHuman(oracle_path(domain.oracles[0]))
    team = gym.make(env_id, max_episode_steps=300)
    alone = gym.make(domain.base_env_id, max_episode_steps=300)
    team_return = rollout_team_return(team, lambda obs: expert(obs)[list(domain.agent_dims)], 1, seed=7)[0]
    expert_return = rollout_team_return(alone, expert.full_action, 1, seed=7)[0]
    assert abs(team_return - expert_return) <= 0.1 * abs(expert_return)


def test_sanity_band_brackets_the_random_ai_below_the_expert_half():
    band = team_sanity_band("MAHalfCheetah", n_episodes=1)
    assert set(band["expert_ai"]) == {"mean", "std"}  # no success rate: the env reports no is_success
    expert_return = oracle_provenance("halfcheetah_seed0")["eval_return_mean"]
    assert abs(band["expert_ai"]["mean"] - expert_return) <= 0.1 * expert_return
    assert band["random_ai"]["mean"] < 0.5 * band["expert_ai"]["mean"]


@pytest.mark.parametrize("env_id", [k for k in MUJOCO_IDS if len(DOMAINS[k].oracles) >= 3])
def test_flexible_set_draws_each_of_its_three_oracles(env_id):
    domain = DOMAINS[env_id]
    env = gym.make(env_id, human_policies="flexible")
    assert len(env.get_wrapper_attr("human_policies")) == len(domain.oracles) == 3
    env.reset(seed=0)
    counts = np.bincount([env.reset()[1]["human_policy_index"] for _ in range(600)], minlength=3)
    np.testing.assert_allclose(counts, 200, atol=60)  # Binomial(600, 1/3): std 11.5
    # Each drawn oracle really acts: the human action is that oracle's action on the state.
    obs, info = env.reset()
    *_, step_info = env.step(env.action_space.sample())
    drawn = MLPActorHuman(oracle_path(domain.oracles[info["human_policy_index"]]), dims=domain.human_dims)
    np.testing.assert_allclose(step_info["human_action"], drawn(obs), atol=1e-6)
    # The provenance files show the oracles differ, on a scale set by random actions.
    report = oracle_provenance(domain.oracles[0])["flexibility_set"]
    assert len(report["mean_human_action_distance"]) == 3
    assert min(report["mean_human_action_distance"].values()) > 0.25 * report["uniform_random_reference"]


def test_flexible_on_a_single_oracle_domain_is_a_clear_error():
    single = [k for k in MUJOCO_IDS if len(DOMAINS[k].oracles) == 1]
    if not single:
        pytest.skip("every domain ships a flexibility set")
    with pytest.raises(ValueError, match=f"{single[0]} ships a single human oracle"):
        TeamPbrlSAC(single[0], human_policies="flexible")


def test_default_human_is_the_first_oracle_and_flexible_reaches_the_model():
    default = TeamPbrlSAC("MAHalfCheetah", buffer_size=1000)
    assert len(default.env.get_attr("human_policies")[0]) == 1  # Specified Orchestration
    flexible = TeamPbrlSAC("MAHalfCheetah", human_policies="flexible", buffer_size=1000)
    assert len(flexible.env.get_attr("human_policies")[0]) == 3


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_team_pbrl_sac_learns_from_feedback_until_the_labels_are_spent(env_id, tiny_schedule):
    # Sessions every 150 steps from step 200: 900 steps pass the step (800) of a fifth session.
    schedule = {**tiny_schedule, "unsupervised_steps": 100, "feedback_freq": 150}
    model = TeamPbrlSAC(env_id.split("-")[0], seed=0, **schedule)
    model.learn(900)
    assert model.num_timesteps == 900
    assert model.feedback_sessions == 4  # at 200, 350, 500 and 650; then the 32 labels are spent
    assert len(model.preferences) == 32 and model.labels_left == 0
    buf = model.replay_buffer
    predicted = model.reward_model.predict(buf.observations[: buf.n_stored], buf.joint_actions(slice(0, buf.n_stored)))
    np.testing.assert_allclose(buf.rewards[: buf.n_stored], predicted, rtol=1e-5, atol=1e-6)  # SAC trains on r_hat


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_rendering_goes_through_the_xml_tracking_camera(env_id):
    with gym.make(env_id, render_mode="rgb_array") as env, gym.make(env_id, render_mode="rgb_array", camera_id=-1) as free:
        renderer = env.unwrapped.mujoco_renderer
        assert mujoco.mj_id2name(renderer.model, mujoco.mjtObj.mjOBJ_CAMERA, renderer.camera_id) == "track"
        assert free.unwrapped.mujoco_renderer.camera_id == -1  # the user's camera replaces it


def test_rendered_cheetah_stays_in_the_frame_as_it_runs():
    """Off-screen (EGL) frames at step 0 and 300: the body stays near the image centre, ~30 m on."""
    code = """
        import json
        import gymnasium as gym
        import numpy as np
        import sb3_teampref

        def body_centre(frame):  # the cheetah's tan and pink geoms: red well above blue
            r, g, b = (frame[..., i].astype(int) for i in range(3))
            ys, xs = np.nonzero((r > b + 40) & (g > b + 10))
            return [xs.mean() / frame.shape[1], ys.mean() / frame.shape[0]] if len(xs) > 200 else None

        out = {}
        for camera, kwargs in (("track", {}), ("fixed", {"camera_id": -1})):
            env = gym.make("MAHalfCheetah-v0", render_mode="rgb_array", **kwargs)
            env.reset(seed=0)
            env.action_space.seed(0)
            first = body_centre(env.render())
            for _ in range(300):  # a random AI with the oracle human runs forward
                env.step(env.action_space.sample())
            out[camera] = [first, body_centre(env.render()), float(env.unwrapped.data.qpos[0])]
            env.close()
        print(json.dumps(out))
    """
    env = {**os.environ, "MUJOCO_GL": "egl"}
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    start, end, x = out["track"]
    assert x > 10  # metres run
    for centre_x, centre_y in (start, end):
        assert abs(centre_x - 0.5) < 0.1 and abs(centre_y - 0.5) < 0.2
    assert out["fixed"][0] is not None and out["fixed"][1] is None  # the free camera stays behind
