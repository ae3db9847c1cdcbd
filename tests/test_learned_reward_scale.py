"""``normalize_learned_reward``: SAC trains on ``r_hat / std(r_hat)``, the std of the stored
learned reward over the buffer at the last relabeling; the stored ``r_hat`` is PEBBLE's (issue 33)."""

import numpy as np
import pytest

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.rewards.reward_source import MIN_REWARD_STD, RewardSource, normalising_scale


def test_the_scale_is_one_over_the_std_with_a_floor_and_bad_scales_are_named():
    rewards = np.array([-0.2, 0.0, 0.1, 0.3])
    assert normalising_scale(rewards) == pytest.approx(1.0 / rewards.std())
    assert normalising_scale(np.full(10, 0.4)) == 1.0 / MIN_REWARD_STD, "a flat reward is not blown up without bound"
    with pytest.raises(ValueError, match="at least one stored reward"):
        normalising_scale(np.zeros(0))
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match=f"finite number > 0, got {bad!r}"):
            RewardSource(lambda obs, act: obs, scale=bad)


def test_a_bad_flag_is_named_before_anything_is_built():
    with pytest.raises(ValueError, match="normalize_learned_reward must be True or False, got 'yes'"):
        TeamPbrlSAC("MAHighwayRight-v0", normalize_learned_reward="yes", buffer_size=100)


@pytest.mark.parametrize(("env", "method"), [("MAHighwayRight-v0", "pebble"), ("MAHopper-v0", "rune")])
def test_sac_trains_on_the_normalised_reward_and_the_buffer_keeps_r_hat(env, method, tiny_schedule, tmp_path, sampled_and_stored):
    model = TeamPbrlSAC(env, method=method, seed=0, normalize_learned_reward=True, **tiny_schedule)
    model.learn(700)
    buffer = model.replay_buffer
    stored_all = buffer.rewards[: buffer.n_stored]
    scale = model.schedule.reward_scale
    assert scale != 1.0 and scale == buffer.reward_source.scale == model.schedule.last_session["reward_scale"]
    # the scale was set at the last relabeling: transitions added since are not in it
    relabelled = model.schedule.last_session["timestep"]
    assert scale == pytest.approx(1.0 / max(stored_all[:relabelled].std(), MIN_REWARD_STD), rel=1e-5)
    assert np.all(np.abs(stored_all) < 1), "the stored reward is the ensemble mean of tanh members"
    sampled, stored, stds = sampled_and_stored(model)
    offset = model.learned_reward_offset
    bonus = buffer.reward_source.beta * stds if method == "rune" else 0.0
    np.testing.assert_allclose(sampled, scale * (stored + offset + bonus), rtol=1e-5, atol=1e-6)
    # saved with the model: a resumed run scales as the uninterrupted one
    model.save(tmp_path / "model")
    loaded = TeamPbrlSAC.load(tmp_path / "model", env=model.get_env())
    assert loaded.schedule.reward_scale == scale and loaded.normalize_learned_reward
