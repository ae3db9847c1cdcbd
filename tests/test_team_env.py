import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from sb3_teampref import ActionSplit, TeamEnv, TeamPbrlSAC
from sb3_teampref.humans import MLPActorHuman, oracle_path, oracle_provenance


def constant_human(value):
    def policy(obs):
        return np.full(3, value, dtype=np.float32)

    return policy


def test_merge_and_split_follow_base_order():
    split = ActionSplit.build(human_dims=[3, 4, 5], agent_dims=[0, 1, 2], joint_dim=6)
    joint = split.merge(np.array([0.0, 0.1, 0.2]), np.array([0.3, 0.4, 0.5]))
    np.testing.assert_allclose(joint, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    interleaved = ActionSplit.build(human_dims=[2, 0], agent_dims=[1, 3], joint_dim=4)
    joint = interleaved.merge(np.array([[10.0, 30.0]]), np.array([[20.0, 0.5]]))
    np.testing.assert_allclose(joint, [[0.5, 10.0, 20.0, 30.0]])
    agent, human = interleaved.split(joint)
    np.testing.assert_allclose(agent, [[10.0, 30.0]])
    np.testing.assert_allclose(human, [[20.0, 0.5]])


def test_step_sends_the_merged_joint_action_to_the_base_env():
    team = gym.make("MAHalfCheetah-v0", human_policies=constant_human(0.25))
    base = gym.make("HalfCheetah-v5")
    team_obs, _ = team.reset(seed=3)
    base_obs, _ = base.reset(seed=3)
    np.testing.assert_allclose(team_obs, base_obs)
    rng = np.random.default_rng(0)
    for _ in range(20):
        agent_action = rng.uniform(-1, 1, 3).astype(np.float32)
        team_obs, team_r, *_, info = team.step(agent_action)
        base_obs, base_r, *_ = base.step(np.concatenate([agent_action, np.full(3, 0.25, np.float32)]))
        np.testing.assert_allclose(info["joint_action"][[0, 1, 2]], agent_action)
        np.testing.assert_allclose(info["human_action"], 0.25)
        assert info["human_source"] == "oracle"
        np.testing.assert_allclose(team_obs, base_obs)
        assert team_r == pytest.approx(base_r)  # the true team reward


def test_flexible_human_draws_each_policy_uniformly_per_episode():
    policies = [constant_human(v) for v in (-0.5, 0.0, 0.5)]
    env = TeamEnv(gym.make("HalfCheetah-v5"), [3, 4, 5], [0, 1, 2], human_policies=policies)
    env.reset(seed=0)
    counts = np.zeros(3)
    n_episodes = 3000
    for _ in range(n_episodes):
        _, info = env.reset()
        counts[info["human_policy_index"]] += 1
    # Binomial(3000, 1/3) has std 25.8: 5 sigma.
    np.testing.assert_allclose(counts, n_episodes / 3, atol=130)
    # Within an episode the drawn human keeps acting.
    _, info = env.reset()
    expected = (-0.5, 0.0, 0.5)[info["human_policy_index"]]
    for _ in range(10):
        *_, info = env.step(env.action_space.sample())
        np.testing.assert_allclose(info["human_action"], expected)


@pytest.mark.parametrize("n_envs", [1, 3])
def test_access_budget_switches_at_the_exact_step(n_envs):
    total, budget = 120, 0.25
    vec = make_vec_env("MAHalfCheetah-v0", n_envs=n_envs, env_kwargs={"access_budget": budget}, seed=0)
    model = TeamPbrlSAC(vec, learning_starts=10_000, buffer_size=1000, seed=0)
    model.learn(total)
    buf = model.replay_buffer
    # Transition at buffer position p of env i has global index p * n_envs + i.
    global_index = np.arange(buf.pos)[:, None] * n_envs + np.arange(n_envs)[None, :]
    expected_oracle = global_index < round(budget * total)
    np.testing.assert_array_equal(buf.human_from_oracle[: buf.pos], expected_oracle)
    assert expected_oracle.sum() == 30


def test_budget_without_schedule_and_evaluation_env():
    full = gym.make("MAHalfCheetah-v0")
    none = gym.make("MAHalfCheetah-v0", access_budget=0.0)
    full.reset(seed=0)
    none.reset(seed=0)
    assert full.step(full.action_space.sample())[-1]["human_source"] == "oracle"
    info = none.step(none.action_space.sample())[-1]
    assert info["human_source"] == "random"
    assert np.all(np.abs(info["human_action"]) <= 1.0)
    # Evaluation envs built by the model always have full access.
    model = TeamPbrlSAC("MAHalfCheetah", access_budget=0.0, buffer_size=1000)
    eval_env = model.make_eval_env()
    eval_env.reset(seed=0)
    assert eval_env.step(eval_env.action_space.sample())[-1]["human_source"] == "oracle"


@pytest.mark.parametrize("algo", ["SAC", "PPO"])
def test_sb3_model_file_as_human_policy(tmp_path, algo):
    import stable_baselines3

    expert = getattr(stable_baselines3, algo)("MlpPolicy", "HalfCheetah-v5", seed=0, device="cpu")
    expert.save(tmp_path / "expert.zip")
    env = gym.make("MAHalfCheetah-v0", human_policies=str(tmp_path / "expert.zip"))
    obs, _ = env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    np.testing.assert_allclose(info["human_action"], expert.predict(obs, deterministic=True)[0][[3, 4, 5]], atol=1e-6)


def test_shipped_oracle_really_runs_forward():
    """A real 1000-step rollout of the full-body expert behind the human oracle."""
    expert = MLPActorHuman(oracle_path("halfcheetah_seed0"))
    env = gym.make("HalfCheetah-v5")
    obs, _ = env.reset(seed=123)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(expert(obs))
        total += reward
        done = terminated or truncated
    assert total >= 4000
    assert oracle_provenance("halfcheetah_seed0")["eval_return_mean"] >= 4000


def test_a_mujoco_domain_does_not_import_highway_env():
    import subprocess
    import sys

    code = (
        "import sys, gymnasium as gym, sb3_teampref; "
        "gym.make('MAHalfCheetah-v0', human_policies='flexible').reset(seed=0); print('highway_env' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "False"
