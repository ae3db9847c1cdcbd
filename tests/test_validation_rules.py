"""One source of validation rules (issue 38 item 5): the zoo's files and the grid specs refuse what
PbrlConfig and TeamEnv refuse, with their messages; specs and study protocols share one lookup."""

import gymnasium as gym
import pytest

from sb3_teampref import FastSAC, TeamPbrlSAC
from sb3_teampref.algorithms.pbrl_config import ARGUMENTS, PbrlConfig
from sb3_teampref.envs.conditions import CONDITION_KWARGS
from sb3_teampref.envs.team_env import TeamEnv
from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec, spec_path
from sb3_teampref.study.protocol import ProtocolError, protocol_path
from sb3_teampref.zoo.config import ZooConfigError, validate_zoo_config

ENV = "MAHalfCheetah-v0"


def grid(**changes):
    """A one-cell grid spec on the CPU profile, as a mapping (nothing is written or run)."""
    return {"envs": [ENV], "conditions": ["specified"], "methods": ["pebble"], "seeds": [0], "n_timesteps": 1000, **changes}


def message(error_class, call):
    with pytest.raises(error_class) as error:
        call()
    return str(error.value)


# Each row a setting PbrlConfig refuses; the zoo's old hand-kept ranges let the last six through.
BAD_SETTINGS = [
    {"segment_length": 0},
    {"max_labels": -5},
    {"unsupervised_steps": -1},
    {"queries_per_session": 50, "max_labels": 10},
    {"method": "pebbel"},
    {"reward_epochs": 0},
    {"state_entropy_k": 0},
    {"query_window": 0},
    {"rune_decay": 1.5},
    {"method": "surf", "surf_tau": 1.5},
    {"method": "surf", "segment_length": 5},
    {"recent_batch_share": 1.0},
    {"recent_batch_share": -0.1},
    {"recent_batch_window": 0},
]


@pytest.mark.parametrize("bad", BAD_SETTINGS, ids=[",".join(f"{k}={v}" for k, v in b.items()) for b in BAD_SETTINGS])
def test_a_setting_pbrl_config_refuses_is_refused_by_the_model_the_zoo_and_the_grid_with_its_message(bad):
    expected = message(ValueError, lambda: PbrlConfig.from_arguments(bad, "mujoco"))
    assert any(repr(v) in expected or str(v) in expected for v in bad.values())  # it names the value
    # The model refuses it before building anything, with the same message.
    assert message(ValueError, lambda: TeamPbrlSAC(ENV, **bad)) == expected
    # The zoo's file check, then a grid spec's params (checked with the profile's entry).
    assert message(ZooConfigError, lambda: validate_zoo_config({ENV: bad})) == f"{ENV}: {expected}"
    assert message(ExperimentSpecError, lambda: load_spec(grid(params=bad))) == f"experiment params: {ENV}: {expected}"


def test_a_bad_manual_backward_is_refused_by_the_models_the_zoo_and_the_grid_with_one_message():
    bad = {"manual_backward": "fast"}  # FastSAC's argument, not PbrlConfig's: checked by its owner
    expected = message(ValueError, lambda: FastSAC("MlpPolicy", "Pendulum-v1", **bad))
    assert expected == "manual_backward must be False, True or 'compile', got 'fast'"
    assert message(ValueError, lambda: TeamPbrlSAC(ENV, **bad)) == expected
    assert message(ZooConfigError, lambda: validate_zoo_config({ENV: bad})) == f"{ENV}: {expected}"
    assert message(ExperimentSpecError, lambda: load_spec(grid(params=bad))) == f"experiment params: {ENV}: {expected}"
    for good in (False, True, "compile"):  # what they take
        validate_zoo_config({ENV: {"manual_backward": good}})
        assert load_spec(grid(params={"manual_backward": good})).params == {"manual_backward": good}


def test_a_grid_refuses_an_unknown_method_with_pbrl_configs_message():
    expected = message(ValueError, lambda: PbrlConfig.from_arguments({"method": "rnue"}, "highway"))
    assert "unknown method 'rnue'; did you mean 'rune'?" in expected
    assert message(ExperimentSpecError, lambda: load_spec(grid(methods=["rnue"]))) == f"experiment: {expected}"


def test_from_arguments_resolves_the_config_the_model_resolves():
    """The zoo checks with PbrlConfig.from_arguments: it must give the model's own config."""
    arguments = {"method": "surf", "surf_crop": 3, "surf_tau": 0.9, "segment_length": 20, "rune_decay": 0.01}
    model = TeamPbrlSAC(ENV, **arguments, reward_epochs=7, learning_starts=5, _init_setup_model=False)
    try:
        resolved = PbrlConfig.from_arguments({**arguments, "reward_epochs": 7, "learning_starts": 5}, "mujoco")
        assert model.config == resolved.for_env(ends_on_fall=False)  # MAHalfCheetah never falls
        assert model.config.surf.crop == 3 and model.config.reward_epochs == 7
    finally:
        model.env.close()
    assert set(ARGUMENTS) >= {"segment_length", "surf_crop", "skip_absorbing_pairs"} and "surf" not in ARGUMENTS


BAD_HUMAN_SIDES = [
    {"access_budget": 1.5},
    {"access_budget": -0.1},
    {"access_budget": True},
    {"human_after_budget": "bcc"},
    {"access_budget": 0.0, "human_after_budget": "bc"},
]


@pytest.mark.parametrize("bad", BAD_HUMAN_SIDES, ids=[",".join(f"{k}={v}" for k, v in b.items()) for b in BAD_HUMAN_SIDES])
def test_a_human_side_team_env_refuses_is_refused_by_the_zoo_and_the_grid_with_its_message(bad):
    base = gym.make("Pendulum-v1")
    try:
        expected = message(ValueError, lambda: TeamEnv(base, [], [0], "halfcheetah_seed0", **bad))
    finally:
        base.close()
    assert message(ZooConfigError, lambda: validate_zoo_config({ENV: {"env_kwargs": bad}})) == f"{ENV}: env_kwargs: {expected}"
    spec_error = message(ExperimentSpecError, lambda: load_spec(grid(conditions=[bad])))
    assert spec_error == f"experiment: condition {bad}: {expected}"


def test_a_conditions_keys_are_team_envs_human_side_arguments():
    assert CONDITION_KWARGS == ("human_policies", "access_budget", "human_after_budget")
    error = message(ExperimentSpecError, lambda: load_spec(grid(conditions=[{"human_policy": "flexible"}])))
    assert "unknown key 'human_policy'; did you mean 'human_policies'?" in error


def test_specs_and_protocols_find_shipped_files_by_name_alike(tmp_path):
    assert spec_path("figure4").name == "figure4.yml" and protocol_path("team_cooperation").name == "team_cooperation.yml"
    assert "no shipped experiment spec 'figure44'; did you mean 'figure4'?" in message(
        ExperimentSpecError, lambda: spec_path("figure44")
    )
    assert "no shipped study protocol 'team_cooperaton'; did you mean 'team_cooperation'?" in message(
        ProtocolError, lambda: protocol_path("team_cooperaton")
    )
    missing = tmp_path / "none.yml"
    assert message(ExperimentSpecError, lambda: spec_path(missing)) == f"no experiment spec at {str(missing)!r}"
    assert message(ProtocolError, lambda: protocol_path(missing)) == f"no study protocol at {str(missing)!r}"
