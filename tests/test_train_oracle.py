"""train_oracle: the centralised MA Highway expert's demonstrations and provenance, on real highway-env runs."""

import json

import gymnasium as gym
import numpy as np
import pytest

import sb3_teampref  # noqa: F401  (registers the base envs)
from sb3_teampref import FastSAC
from sb3_teampref.cli.train_oracle import main
from sb3_teampref.humans.drivers import ScriptedTeamDriver
from sb3_teampref.humans.train_oracle import add_demonstrations

RIGHT = "sb3_teampref/HighwayOvertakeRight-v0"


def test_demonstrations_are_the_scripted_drivers_steps_stored_as_sb3_would():
    env = gym.make(RIGHT, config={"crash_terminal": True})
    model = FastSAC("MlpPolicy", env, buffer_size=2000, seed=0)
    stats = add_demonstrations(model, env, episodes=3, seed=1000)
    buffer = model.replay_buffer
    assert stats["transitions"] == buffer.pos and stats["episodes"] == 3

    # The same episodes driven again, outside the buffer: the stored steps are exactly them.
    replay = gym.make(RIGHT, config={"crash_terminal": True})
    driver = ScriptedTeamDriver.for_env(replay.unwrapped)
    row, successes = 0, []
    for episode in range(3):
        obs, _ = replay.reset(seed=1000 + episode)
        driver.reset()
        while True:
            action = driver(replay.unwrapped)
            next_obs, reward, terminated, truncated, info = replay.step(action)
            np.testing.assert_array_equal(buffer.observations[row, 0], obs)
            np.testing.assert_array_equal(buffer.next_observations[row, 0], next_obs)
            np.testing.assert_array_equal(buffer.actions[row, 0], action)
            assert buffer.rewards[row, 0] == np.float32(reward)
            assert buffer.dones[row, 0] == (terminated or truncated)
            # A 30 s end is a timeout (bootstrapped), a crash a terminal state.
            assert buffer.timeouts[row, 0] == (truncated and not terminated)
            obs, row = next_obs, row + 1
            if terminated or truncated:
                break
        successes.append(info["is_success"])
    assert row == buffer.pos and stats["success_rate"] == pytest.approx(np.mean(successes))


def test_train_oracle_with_demonstrations_records_them_and_a_resume_adds_none(tmp_path, capsys):
    args = [
        "--env",
        RIGHT,
        "--steps",
        "200",
        "--eval-freq",
        "200",
        "--eval-episodes",
        "1",
        "--final-episodes",
        "1",
        "--demonstrations",
        "2",
        "--out",
        str(tmp_path / "out"),
        "--workdir",
        str(tmp_path / "work"),
        "--name",
        "right",
    ]
    main(args)
    record = json.loads((tmp_path / "out" / "right.json").read_text())
    assert record["demonstrations"]["episodes"] == 2 and record["demonstrations"]["transitions"] == 300
    assert "--demonstrations 2" in record["command"] and record["steps_trained"] == 200
    assert record["resumed_from_step"] == 0
    model = FastSAC.load(tmp_path / "work" / "last.zip")
    model.load_replay_buffer(tmp_path / "work" / "last_buffer.pkl")
    # The demonstrations, then SAC's own steps (SB3 callbacks save in on_step, before that
    # step's transition is stored: one fewer).
    assert model.replay_buffer.pos == 300 + 199
    main(args)  # the same command again: it resumes (nothing left to train) and adds no demonstrations
    model.load_replay_buffer(tmp_path / "work" / "last_buffer.pkl")
    assert model.replay_buffer.pos == 300 + 199 and not model.replay_buffer.full
    main([*args[:3], "400", *args[4:]])  # resumed with more steps: the buffer grows, nothing is overwritten
    model.load_replay_buffer(tmp_path / "work" / "last_buffer.pkl")
    assert model.replay_buffer.pos == 300 + 199 + 199 and not model.replay_buffer.full
    # The evaluation history carries over whole, success rates included (MA Highway reports them).
    history = np.load(tmp_path / "work" / "evaluations.npz")
    assert history["timesteps"].tolist() == [200, 400] and len(history["successes"]) == 2
    assert json.loads((tmp_path / "out" / "right.json").read_text())["resumed_from_step"] == 200
    assert capsys.readouterr().out.count("demonstrations: {") == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env", "HalfCheetah-v5", "--demonstrations", "2"], "'HalfCheetah-v5' is not an MA Highway base env"),
        (["--env", RIGHT, "--demonstrations", "-1"], "--demonstrations must be >= 0 episodes, got -1"),
        (["--env", "HalfCheetah-v5", "--select-by", "success"], "'HalfCheetah-v5' does not"),
        (["--env", RIGHT, "--select-by", "success", "--stop-at", "50"], "cannot be combined with --select-by success"),
    ],
)
def test_bad_flags_stop_before_any_training(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit):
        main([*args, "--workdir", str(tmp_path / "work"), "--out", str(tmp_path / "out")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "work" / "last.zip").exists()


def test_a_resume_with_more_steps_grows_the_buffer_instead_of_overwriting_the_demonstrations(tmp_path):
    from sb3_teampref.humans.train_oracle import grow_replay_buffer

    env = gym.make(RIGHT)
    model = FastSAC("MlpPolicy", env, buffer_size=200, seed=0)
    add_demonstrations(model, env, episodes=1, seed=1000)  # 150 steps: MA Highway's episodes never end early
    buffer = model.replay_buffer
    first = buffer.observations[:150].copy()
    grow_replay_buffer(buffer, 400)
    assert buffer.buffer_size == 400 and buffer.pos == 150 and not buffer.full
    np.testing.assert_array_equal(buffer.observations[:150], first)
    # A full ring is unrolled oldest first.
    add_demonstrations(model, env, episodes=2, seed=2000)  # 150 + 300 = 450 > 400: wraps by 50
    assert buffer.full and buffer.pos == 50
    newest = buffer.observations[49].copy()
    grow_replay_buffer(buffer, 600)
    assert buffer.pos == 400 and not buffer.full
    np.testing.assert_array_equal(buffer.observations[399], newest)
    np.testing.assert_array_equal(buffer.observations[:100], first[50:])
    grow_replay_buffer(buffer, 100)  # never shrinks
    assert buffer.buffer_size == 600


def test_normalize_obs_trains_behind_vecnormalize_and_exports_an_actor_of_raw_observations(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sb3_teampref.humans.policies import MLPActorHuman

    work, out = tmp_path / "work", tmp_path / "out"
    args = ["--env", RIGHT, "--steps", "300", "--eval-freq", "150", "--eval-episodes", "1", "--final-episodes", "1"]
    args += ["--normalize-obs", "--out", str(out), "--workdir", str(work), "--name", "right"]
    main(args)
    record = json.loads((out / "right.json").read_text())
    assert record["normalize_obs"] is True and "--normalize-obs" in record["command"]

    best = FastSAC.load(work / "best_model.zip")
    stats = VecNormalize.load(str(work / "best_vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(RIGHT)]))
    assert stats.obs_rms.count > 100 and not stats.norm_reward
    # The exported actor takes raw observations and acts as the model does behind the normaliser.
    actor = MLPActorHuman(out / "right.npz")
    env = gym.make(RIGHT)
    raw = np.stack([env.reset(seed=s)[0] for s in range(5)])
    expected, _ = best.predict(stats.normalize_obs(raw), deterministic=True)
    np.testing.assert_allclose(actor.full_action(raw), expected, atol=1e-5)
    assert not np.allclose(actor.full_action(raw), best.predict(raw, deterministic=True)[0], atol=1e-3)

    # A resume carries on from the checkpointed statistics.
    count = VecNormalize.load(str(work / "last_vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(RIGHT)])).obs_rms.count
    main([*args[:3], "450", *args[4:]])
    resumed = VecNormalize.load(str(work / "last_vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(RIGHT)]))
    assert resumed.obs_rms.count >= count + 149


class _EvaluationOutcomes(gym.Wrapper):
    """The real MA Highway env, whose episodes report the ``is_success`` and the extra return that
    the test sets for the model's current timestep: a few hundred steps of SAC overtake nobody."""

    def __init__(self, env: gym.Env, outcome):
        super().__init__(env)
        self.outcome = outcome

    def reset(self, **kwargs):
        self.success, self.bonus = self.outcome()
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        steps = self.env.unwrapped.config["duration"] * self.env.unwrapped.config["policy_frequency"]
        return obs, reward + self.bonus / steps, terminated, truncated, {**info, "is_success": self.success}


@pytest.mark.parametrize("select_by", ["success", "return"])
def test_the_best_model_is_the_evaluation_of_the_best_success_rate_even_against_a_better_return(tmp_path, select_by):
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.monitor import Monitor

    from sb3_teampref.humans.train_oracle import _EvalCallbackBySuccess

    # (is_success, extra return) of the evaluation at each timestep: the success at step 50
    # comes with a lower return than the failure at step 100.
    outcomes = {50: (True, 0.0), 100: (False, 1000.0), 150: (True, -1000.0), 200: (True, 2000.0)}
    model = FastSAC("MlpPolicy", gym.make(RIGHT), learning_starts=1000, seed=0)
    eval_env = Monitor(_EvaluationOutcomes(gym.make(RIGHT), lambda: outcomes.get(model.num_timesteps, (False, 0.0))))
    kinds = {"success": _EvalCallbackBySuccess, "return": EvalCallback}

    def evaluations() -> EvalCallback:
        return kinds[select_by](eval_env, n_eval_episodes=1, eval_freq=50, best_model_save_path=str(tmp_path), verbose=0)

    first = evaluations()
    model.learn(100, callback=first)
    if select_by == "return":  # SB3's choice: the failure of the better return
        assert first.best_mean_reward > 500 and not (tmp_path / "best_model.json").exists()
        return
    assert first.best_mean_reward < 500
    assert json.loads((tmp_path / "best_model.json").read_text())["timestep"] == 50
    # A resumed run reads the record back: a success of lower return does not replace it, a better one does.
    model.learn(50, callback=evaluations(), reset_num_timesteps=False)
    assert json.loads((tmp_path / "best_model.json").read_text())["timestep"] == 50
    model.learn(50, callback=evaluations(), reset_num_timesteps=False)
    best = json.loads((tmp_path / "best_model.json").read_text())
    assert best["timestep"] == 200 and best["success_rate"] == 1.0 and best["return_mean"] > 1000
