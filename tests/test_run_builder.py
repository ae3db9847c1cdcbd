"""The run builder: one hyperparameter order and one constructor for every entry point."""

import pytest
from stable_baselines3 import SAC

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.algorithms.fast_sac import FastSAC
from sb3_teampref.zoo.config import ZooConfigError
from sb3_teampref.zoo.run_builder import (
    build_run,
    make_model,
    method_layer,
    method_overrides,
    profile_entry,
    reference_class,
    run_hyperparams,
)

HIGHWAY = "MAHighwayRight-v0"


def test_profile_entry_then_method_preset_then_overrides():
    entry = profile_entry(HIGHWAY, "cpu")
    assert entry["method"] == "pebble" and entry["segment_length"] != 15
    hp = run_hyperparams(HIGHWAY, "surf", "cpu", n_timesteps=5000)
    assert hp["method"] == "surf" and hp["segment_length"] == 15  # Table 7's, over the profile's
    assert hp["buffer_size"] == 5000 and "n_timesteps" not in hp and "env_kwargs" not in hp and "policy" not in hp
    # an override wins over the preset, except the method asked for
    hp = run_hyperparams(HIGHWAY, "surf", "cpu", {"segment_length": 7, "method": "rune", "buffer_size": 9})
    assert (hp["segment_length"], hp["method"], hp["buffer_size"]) == (7, "surf", 9)
    assert method_overrides(HIGHWAY, "rune") == {"method": "rune", "segment_length": 20}
    # a reference keeps its learner's arguments only: SB3 SAC's, and FastSAC's manual_backward
    hp = run_hyperparams(HIGHWAY, "sac", "paper", {"max_labels": 5, "manual_backward": True})
    assert "method" not in hp and "max_labels" not in hp and "manual_backward" not in hp and hp["batch_size"] == 1024
    fast = run_hyperparams(HIGHWAY, "fastsac", "paper", {"max_labels": 5, "manual_backward": True})
    assert fast == {**hp, "manual_backward": True}
    # no profile: the overrides and the method alone (the learner's defaults for the rest)
    assert run_hyperparams(HIGHWAY, "pebble", None, {"max_labels": 5}) == {"max_labels": 5, "method": "pebble"}


def test_method_layer_is_the_one_order_the_zoo_and_the_grid_share():
    # the preset under the overrides, the method asked for over both; no method: the overrides alone
    assert method_layer(HIGHWAY, "surf", {"segment_length": 7, "max_labels": 5}) == {
        "segment_length": 7,
        "max_labels": 5,
        "method": "surf",
    }
    assert method_layer(HIGHWAY, "surf", {"method": "rune"})["method"] == "surf"
    assert method_layer(HIGHWAY, "rune") == method_overrides(HIGHWAY, "rune")
    assert method_layer(HIGHWAY, None, {"segment_length": 7}) == {"segment_length": 7}
    # run_hyperparams is the profile's entry with that layer on top (the RL Zoo keys left out)
    entry = profile_entry(HIGHWAY, "cpu")
    layered = {**entry, **method_layer(HIGHWAY, "surf", {"max_labels": 5})}
    assert run_hyperparams(HIGHWAY, "surf", "cpu", {"max_labels": 5}) == {
        k: v for k, v in layered.items() if k not in ("n_timesteps", "env_kwargs", "policy")
    }


def test_make_model_picks_the_learner_of_the_method():
    assert type(make_model("fastsac", "MAHalfCheetah-v0", seed=2)) is FastSAC
    model = make_model("rune", "MAHalfCheetah-v0", seed=2, method="rune", max_labels=30)
    assert type(model) is TeamPbrlSAC and model.config.method == "rune" and model.seed == 2


def test_bad_input_is_named_before_any_env_is_built():
    with pytest.raises(ZooConfigError, match=r"\['normalize'\] are RL Zoo keys"):
        run_hyperparams(HIGHWAY, "pebble", "cpu", {"normalize": True})
    with pytest.raises(ValueError, match="'sacc' is no reference method"):
        reference_class("sacc")


def test_build_run_makes_the_learner_with_the_condition_and_the_resolved_arguments():
    model = build_run(HIGHWAY, {"access_budget": 0.5}, "rune", 3, "cpu", {"max_labels": 40}, n_timesteps=2000)
    assert isinstance(model, TeamPbrlSAC) and model.config.method == "rune" and model.config.segment_length == 20
    assert model.config.max_labels == 40 and model.replay_buffer.buffer_size == 2000 and model.seed == 3
    assert model.get_env().get_attr("access_budget")[0] == 0.5
    reference = build_run(HIGHWAY, {"access_budget": 1.0}, "fastsac", 1, "paper", n_timesteps=2000)
    assert isinstance(reference, FastSAC) and reference.batch_size == 1024 and reference.seed == 1
    plain = build_run("MAHalfCheetah", None, "pebble", 0, None, {"max_labels": 30}, verbose=0)
    assert type(plain) is TeamPbrlSAC and plain.config.max_labels == 30 and plain.team_env_id == "MAHalfCheetah-v0"
    assert isinstance(build_run(HIGHWAY, None, "sac", 0, None), SAC)
