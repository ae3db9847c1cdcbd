"""Behaviour cloning of the human after the access budget (``human_after_budget="bc"``).

Real components throughout: MuJoCo team envs, SB3's training loop with the reward-model
callback, the replay buffer's oracle-sourced pairs, save and load; tiny budgets.
"""

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import TINY_GRID_PARAMS
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.algorithms import builders
from sb3_teampref.envs import registry
from sb3_teampref.envs.registry import make_team_env
from sb3_teampref.experiments.cell import CELL_FILES, run_cell
from sb3_teampref.experiments.spec import CONDITIONS, ExperimentSpecError, load_spec
from sb3_teampref.humans.human_model import HumanModel, holdout_mask
from sb3_teampref.zoo.config import ZooConfigError, check_entry

CHEETAH = "MAHalfCheetah-v0"
OBS_DIM = 17


class LinearHuman:
    """A known human: ``clip(W obs + b, -1, 1)`` on the front leg's three joints."""

    def __init__(self, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.weight = rng.normal(0.0, 0.05, size=(3, OBS_DIM)).astype(np.float32)
        self.bias = rng.uniform(-0.3, 0.3, size=3).astype(np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(obs, dtype=np.float32) @ self.weight.T + self.bias, -1.0, 1.0)


class SourceRecorder(BaseCallback):
    """Records ``info["human_source"]`` per global step, and checks each model step's action."""

    def __init__(self):
        super().__init__()
        self.sources: dict[int, str] = {}
        self.fits_at_first_model_step: int | None = None

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        first = self.num_timesteps - len(infos)
        for i, info in enumerate(infos):
            self.sources[first + i] = info["human_source"]
            if info["human_source"] == "model":
                if self.fits_at_first_model_step is None:
                    self.fits_at_first_model_step = int(self.model.human_model.n_fits)
                # The env acted with the model's prediction for the observation it saw.
                expected = self.model.human_model.predict(self.model._last_obs[i])
                np.testing.assert_allclose(info["human_action"], expected, atol=1e-6)
        return True


def test_bc_recovers_a_known_linear_human(tiny_schedule):
    human = LinearHuman()
    model = TeamPbrlSAC(
        "MAHalfCheetah",
        human_policies=[human],
        access_budget=0.75,
        human_after_budget="bc",
        human_model_kwargs={"gradient_steps": 1000},
        seed=0,
        **tiny_schedule,
    )
    model.learn(1200)
    buffer = model.replay_buffer
    n = buffer.n_stored
    assert buffer.human_from_oracle[:n].sum() == 900
    fit = model.last_human_model_fit
    assert fit.n_train + fit.n_holdout == 900 and fit.n_holdout > 0
    # States it never trained on: the last 300 steps, where the model acted.
    after = buffer.observations[900:n, 0]
    truth = human(after)
    error = np.mean((model.human_model.predict(after) - truth) ** 2)
    # Measured: 1.2% of the variance (seed 0), 0.7% (seed 1); held-out blocks 0.6%, 0.5%.
    assert error < 0.03 * truth.var(), (error, truth.var())
    assert fit.holdout_mse < 0.03 * truth.var()


def test_one_model_of_a_flexible_human_is_the_mean_of_the_policies_actions():
    # Two humans that disagree everywhere: +0.5 and -0.5; one model of the mixture predicts 0.
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(2000, OBS_DIM)).astype(np.float32)
    actions = np.where(rng.random((2000, 1)) < 0.5, 0.5, -0.5).repeat(3, axis=1)
    torch.manual_seed(0)  # the weights follow torch's global seed: not whatever ran before in this worker
    model = HumanModel(OBS_DIM, spaces.Box(-1.0, 1.0, (3,), np.float32), gradient_steps=500, seed=0)
    model.fit(obs, actions)
    assert np.abs(model.predict(obs).mean(axis=0)).max() < 0.05


def test_holdout_blocks_are_whole_runs_of_steps():
    held = holdout_mask(np.arange(1000), share=0.1)
    assert 0.08 < held.mean() < 0.12 and not held[:50].any()
    starts = np.flatnonzero(np.diff(held.astype(int)) == 1) + 1
    assert all(held[s : s + 50].all() for s in starts)
    assert not holdout_mask(np.arange(5)).any()


@pytest.mark.parametrize("n_envs", [1, 2])
def test_the_source_switches_exactly_at_the_budget_step(tiny_schedule, n_envs, tmp_path):
    total = 702  # access ends at round(0.5 * 702) = 351: mid vec step for n_envs=2
    env = make_vec_env(CHEETAH, n_envs=n_envs, env_kwargs={"access_budget": 0.5, "human_after_budget": "bc"})
    model = TeamPbrlSAC(env, seed=0, human_model_kwargs={"gradient_steps": 50}, **tiny_schedule)
    assert model.human_after_budget == "bc"
    model.set_logger(configure(str(tmp_path), ["csv"]))
    recorder = SourceRecorder()
    model.learn(total, callback=recorder)
    expected = ["oracle" if g < 351 else "model" for g in range(total)]
    assert [recorder.sources[g] for g in range(total)] == expected
    # One refit at the first session (step 300), then the final fit before step 351.
    assert recorder.fits_at_first_model_step == 2 == int(model.human_model.n_fits)
    assert model.replay_buffer.human_from_oracle.sum() == 351
    # Both fits reach the logs: the session's row and the final fit's own row.
    progress = pd.read_csv(tmp_path / "progress.csv")
    mse = progress["pref/human_model_mse"].dropna()
    assert len(mse) == 2 and np.isfinite(mse).all()
    assert mse.iloc[-1] == pytest.approx(model.last_human_model_fit.holdout_mse)


class SnapshotAt(BaseCallback):
    """The actor's and the reward model's weights, and the buffer's actions, at one step."""

    def __init__(self, step: int):
        super().__init__()
        self.step, self.snapshot = step, None

    def _on_step(self) -> bool:
        if self.num_timesteps == self.step:
            self.snapshot = (
                [p.detach().clone() for p in self.model.actor.parameters()],
                [p.detach().clone() for p in self.model.reward_model.parameters()],
                self.model.replay_buffer.actions[: self.step].copy(),
            )
        return True


def test_with_one_seed_random_and_cloned_human_after_the_budget_are_one_run_until_the_budget(tiny_schedule):
    """The human model draws its initial weights from a torch RNG of its own, so the cloned-human
    condition is the random-actions condition's own run until the budget step: conditions compare
    on common random numbers (fitting it twice, at step 300 and at the budget, draws no more)."""
    snapshots = {}
    for after, human_model_kwargs in (("random", None), ("bc", {"gradient_steps": 50})):
        model = TeamPbrlSAC(
            CHEETAH,
            seed=3,
            access_budget=0.5,
            human_after_budget=after,
            human_model_kwargs=human_model_kwargs,
            **tiny_schedule,
        )
        snapshot = SnapshotAt(351)  # access ends at round(0.5 * 702)
        model.learn(702, callback=snapshot)
        snapshots[after] = snapshot.snapshot
    assert model.human_model.fitted
    (actor_r, reward_r, actions_r), (actor_bc, reward_bc, actions_bc) = snapshots["random"], snapshots["bc"]
    assert len(actor_r) == len(actor_bc) and all(a.equal(b) for a, b in zip(actor_r, actor_bc, strict=True))
    assert all(a.equal(b) for a, b in zip(reward_r, reward_bc, strict=True))
    np.testing.assert_array_equal(actions_r, actions_bc)


def test_save_and_load_keep_the_human_model_and_evaluation_uses_the_real_human(tiny_schedule, tmp_path):
    model = TeamPbrlSAC(
        "MAHalfCheetah", access_budget=0.5, human_after_budget="bc", human_model_kwargs={"gradient_steps": 50}, **tiny_schedule
    )
    model.learn(600)
    model.save(tmp_path / "model.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    obs = np.random.default_rng(0).normal(size=(8, OBS_DIM))
    np.testing.assert_array_equal(loaded.human_model.predict(obs), model.human_model.predict(obs))
    assert loaded.human_model.fitted and loaded.human_after_budget == "bc"
    assert loaded.human_model.optimizer.state_dict()["state"]  # Adam's moments came back too
    # Resumed past the budget, the loaded model acts for the human at once.
    recorder = SourceRecorder()
    loaded.learn(50, reset_num_timesteps=False, callback=recorder)
    assert set(recorder.sources.values()) == {"model"}
    # Evaluation: the real human, full access.
    eval_env = model.make_eval_env()
    try:
        assert eval_env.get_wrapper_attr("human_after_budget") == "random"
        assert eval_env.get_wrapper_attr("access_budget") == 1.0
        eval_env.reset(seed=0)
        assert eval_env.step(eval_env.action_space.sample())[4]["human_source"] == "oracle"
    finally:
        eval_env.close()


def _one_line(error: pytest.ExceptionInfo) -> str:
    message = str(error.value)
    assert "\n" not in message
    return message


@pytest.fixture
def no_env_build(monkeypatch):
    """Fail the test if a team env is built: the bad value must be caught before any work."""

    def boom(*args, **kwargs):
        raise AssertionError("an env was built before the bad value was reported")

    monkeypatch.setattr(builders, "make_team_env", boom)
    monkeypatch.setattr(registry.gym, "make", boom)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"human_after_budget": "bcc"},
            ValueError,
            r"human_after_budget must be one of \['random', 'bc'\], got 'bcc'; did you mean 'bc'",
        ),
        ({"human_after_budget": True}, ValueError, r"got True"),
        (
            {"human_after_budget": "bc", "access_budget": 0.0},
            ValueError,
            r"needs access_budget > 0, got access_budget=0.0.*nothing to clone",
        ),
        (
            {"human_model_kwargs": {"gradient_steps": 5}},
            ValueError,
            r"human_model_kwargs=.* apply only with human_after_budget='bc'",
        ),
        (
            {"human_after_budget": "bc", "human_model_kwargs": {"gradient_step": 5}},
            TypeError,
            r"'gradient_step'; did you mean 'gradient_steps'",
        ),
    ],
)
def test_bad_values_fail_before_any_work(no_env_build, kwargs, error, match):
    with pytest.raises(error, match=match) as info:
        TeamPbrlSAC("MAHalfCheetah", **kwargs)
    _one_line(info)


def test_bad_values_of_the_env_and_the_configs(no_env_build):
    with pytest.raises(ValueError, match=r"MAHalfCheetah-v0: human_after_budget must be .* got 'bcc'") as info:
        make_team_env(CHEETAH, human_after_budget="bcc")
    _one_line(info)
    with pytest.raises(ValueError, match="nothing to clone"):
        make_team_env(CHEETAH, access_budget=0, human_after_budget="bc")
    with pytest.raises(ZooConfigError, match=r"env_kwargs: human_after_budget must be .* got 'bcc'") as info:
        check_entry(CHEETAH, {"env_kwargs": {"human_after_budget": "bcc"}})
    _one_line(info)
    with pytest.raises(ZooConfigError, match="nothing to clone"):
        check_entry(CHEETAH, {"env_kwargs": {"access_budget": 0.0, "human_after_budget": "bc"}})
    check_entry(CHEETAH, {"env_kwargs": {"access_budget": 0.1, "human_after_budget": "bc"}})


def test_the_grid_condition_and_its_checks():
    assert CONDITIONS["partial_access_bc"]["mujoco"] == {"access_budget": 0.1, "human_after_budget": "bc"}
    spec = {"envs": [CHEETAH], "methods": ["pebble"], "seeds": [0], "n_timesteps": 1000}
    loaded = load_spec({**spec, "conditions": ["partial_access", "partial_access_bc"]})
    cells = {c.condition: c for c in loaded.cells()}
    assert loaded.env_kwargs(cells["partial_access_bc"]) == {"access_budget": 0.1, "human_after_budget": "bc"}
    assert "human_after_budget" not in loaded.env_kwargs(cells["partial_access"])
    with pytest.raises(ExperimentSpecError, match=r"got 'bcc'") as info:
        load_spec({**spec, "conditions": [{"name": "x", "access_budget": 0.1, "human_after_budget": "bcc"}]})
    _one_line(info)
    with pytest.raises(ExperimentSpecError, match="nothing to clone"):
        load_spec({**spec, "conditions": [{"access_budget": 0.0, "human_after_budget": "bc"}]})


def test_a_budget_of_no_steps_fails_at_learn_start(tiny_schedule):
    model = TeamPbrlSAC("MAHalfCheetah", access_budget=0.001, human_after_budget="bc", **tiny_schedule)
    with pytest.raises(ValueError, match=r"access_budget=0.001 of 400 steps gives 0 step\(s\).*nothing to clone") as info:
        model.learn(400)
    _one_line(info)
    assert model.num_timesteps == 0


def test_an_env_instance_keeps_its_own_setting_and_another_learner_gets_a_clear_error():
    env = gym.make(CHEETAH, access_budget=0.5, human_after_budget="bc")
    try:
        with pytest.raises(ValueError, match="only when env is an id"):
            TeamPbrlSAC(env, human_after_budget="random")
        env.get_wrapper_attr("set_access_schedule")(4)  # a 4-step run: access for steps 0 and 1
        env.reset(seed=0)
        assert [env.step(env.action_space.sample())[4]["human_source"] for _ in range(2)] == ["oracle"] * 2
        with pytest.raises(RuntimeError, match=r"global step 2, after the access budget of 2 steps, with no human model") as info:
            env.step(env.action_space.sample())
        _one_line(info)
    finally:
        env.close()


def test_a_grid_cell_of_partial_access_bc_trains_saves_and_evaluates_with_the_real_human(tmp_path):
    params = {**TINY_GRID_PARAMS, "human_model_kwargs": {"gradient_steps": 20}}
    spec = load_spec(
        {
            "envs": ["MAHopper-v0"],
            "conditions": ["partial_access_bc"],
            "methods": ["pebble"],
            "seeds": [0],
            "n_timesteps": 500,  # access for the first 50 steps
            "eval_freq": 250,
            "eval_episodes": 1,
            "params": params,
        }
    )
    (cell,) = spec.cells()
    assert run_cell(spec, cell, tmp_path) == "done", (tmp_path / cell.key / CELL_FILES["error"]).read_text()
    model = TeamPbrlSAC.load(tmp_path / cell.key / CELL_FILES["model"])
    try:
        assert model.human_after_budget == "bc" and model.human_model.fitted
        assert model.get_env().get_attr("human_after_budget") == ["bc"]
        eval_env = model.make_eval_env()
        assert eval_env.get_wrapper_attr("human_after_budget") == "random"
        eval_env.close()
    finally:
        model.get_env().close()


def test_a_grids_human_model_kwargs_apply_to_its_cloned_human_cells_only(tmp_path):
    # params are the whole grid's: its specified, no-access and reference cells have no cloned
    # human, and build as without them (TeamPbrlSAC itself refuses them there, above).
    from sb3_teampref.experiments.cell import _build_model, cell_hyperparams

    params = {**TINY_GRID_PARAMS, "human_model_kwargs": {"gradient_steps": 20}}
    spec = load_spec(
        {
            "envs": ["MAHopper-v0"],
            "conditions": ["specified", "no_access", "partial_access", "partial_access_bc"],
            "methods": ["pebble"],
            "seeds": [0],
            "n_timesteps": 500,
            "params": params,
            "references": ["sac"],
        }
    )
    cells = {c.condition if not c.is_reference else c.method: c for c in spec.cells()}
    assert set(cells) == {"specified", "no_access", "partial_access", "partial_access_bc", "sac"}
    for name, cell in cells.items():
        hyperparams = cell_hyperparams(spec, cell)
        assert ("human_model_kwargs" in hyperparams) == (name == "partial_access_bc"), name
        (tmp_path / name).mkdir()  # the cell's folder, where its labels go
        model = _build_model(spec, cell, hyperparams, tmp_path / name)
        try:
            if name == "partial_access_bc":
                assert model.human_model_kwargs == {"gradient_steps": 20}
                assert model.human_model.gradient_steps == 20
            elif name != "sac":
                assert model.human_after_budget == "random" and model.human_model_kwargs == {}
        finally:
            model.get_env().close()
