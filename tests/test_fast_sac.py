"""FastSAC: SB3's SAC update to float32 precision, SB3-loadable zips, and TeamPbrlSAC on top."""

import copy
import json
import re
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure

from sb3_teampref import FastSAC, TeamPbrlSAC

ENV_ID = "HalfCheetah-v5"


@pytest.fixture(scope="module")
def real_buffer():
    """300 real HalfCheetah-v5 transitions (random actions, no training)."""
    collector = SAC("MlpPolicy", ENV_ID, learning_starts=10_000, buffer_size=1000, seed=0)
    collector.learn(300)
    return collector.replay_buffer


def _model(cls, ent_coef, n_critics, buffer, manual_backward=False, **kwargs):
    policy_kwargs = dict(n_critics=n_critics, **kwargs.pop("policy_kwargs", {}))
    model = cls("MlpPolicy", ENV_ID, ent_coef=ent_coef, policy_kwargs=policy_kwargs, buffer_size=1000, seed=0, **kwargs)
    if manual_backward:
        model.manual_backward = True
    model.set_logger(configure(None, []))
    model.replay_buffer = copy.deepcopy(buffer)
    return model


@pytest.mark.parametrize("manual_backward", [False, True], ids=["autograd", "manual_backward"])
@pytest.mark.parametrize("n_critics", [2, 3])
@pytest.mark.parametrize("ent_coef", ["auto", 0.1])
def test_one_gradient_step_matches_sb3_sac(real_buffer, ent_coef, n_critics, manual_backward):
    sac = _model(SAC, ent_coef, n_critics, real_buffer)
    fast = _model(FastSAC, ent_coef, n_critics, real_buffer, manual_backward)
    fast.policy.load_state_dict(sac.policy.state_dict())
    if sac.log_ent_coef is not None:
        with th.no_grad():
            fast.log_ent_coef.copy_(sac.log_ent_coef)
    logged = {}
    for model in (sac, fast):
        np.random.seed(1)  # the replay batch
        th.manual_seed(2)  # the actor's noise
        model.train(gradient_steps=1, batch_size=64)
        logged[model] = dict(model.logger.name_to_value)

    assert fast._fast_view() is not None  # the fast path ran, not SB3's fallback
    assert (fast._manual_pass is not None) == manual_backward  # and the hand-written backward when asked
    keys = ["train/actor_loss", "train/critic_loss", "train/ent_coef"] + (["train/ent_coef_loss"] if ent_coef == "auto" else [])
    for key in keys:
        assert logged[fast][key] == pytest.approx(logged[sac][key], abs=1e-5, rel=1e-5), key
    sac_state, fast_state = sac.policy.state_dict(), fast.policy.state_dict()
    assert list(sac_state) == list(fast_state)  # SB3's layout: actor, critic.qf<i>, critic_target.qf<i>
    for name, value in sac_state.items():
        th.testing.assert_close(fast_state[name], value, atol=1e-5, rtol=1e-5, msg=name)
    if ent_coef == "auto":
        th.testing.assert_close(fast.log_ent_coef, sac.log_ent_coef, atol=1e-5, rtol=1e-5)
        assert fast.log_ent_coef.item() != 0.0  # it was updated


@pytest.mark.parametrize("manual_backward", [False, True], ids=["autograd", "manual_backward"])
def test_one_sgd_step_matches_sb3_sac(real_buffer, manual_backward):
    # Adam's steps do not change when a gradient is scaled; SGD at lr 1 moves each parameter by
    # its gradient, so this checks the gradients' values themselves.
    kwargs = dict(learning_rate=1.0, policy_kwargs=dict(optimizer_class=th.optim.SGD))
    sac = _model(SAC, 0.1, 2, real_buffer, **kwargs)
    fast = _model(FastSAC, 0.1, 2, real_buffer, manual_backward, **kwargs)
    fast.policy.load_state_dict(sac.policy.state_dict())
    for model in (sac, fast):
        np.random.seed(1)
        th.manual_seed(2)
        model.train(gradient_steps=1, batch_size=64)
    assert (fast._manual_pass is not None) == manual_backward
    sac_state, fast_state = sac.policy.state_dict(), fast.policy.state_dict()
    for name, value in sac_state.items():
        th.testing.assert_close(fast_state[name], value, atol=1e-5, rtol=1e-5, msg=name)


def test_zip_loads_with_plain_sb3_sac_and_predicts_the_same(tmp_path):
    model = FastSAC("MlpPolicy", ENV_ID, learning_starts=100, batch_size=64, buffer_size=1000, seed=0)
    model.learn(200)
    assert model._n_updates > 0
    model.save(tmp_path / "fast.zip")

    loaded = SAC.load(tmp_path / "fast.zip", device="cpu")
    assert type(loaded.policy) is type(model.policy)  # SB3's SACPolicy
    obs = np.stack([gym.make(ENV_ID).reset(seed=s)[0] for s in range(8)])
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    reloaded = FastSAC.load(tmp_path / "fast.zip", device="cpu")
    np.testing.assert_array_equal(reloaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_manual_backward_rejects_an_unknown_value():
    model = FastSAC("MlpPolicy", ENV_ID, buffer_size=100, seed=0)
    for bad in ("fast", 1.0, None):
        with pytest.raises(ValueError, match=repr(bad)):
            model.manual_backward = bad
    assert model.manual_backward is False


def _pendulum(**kwargs):
    """A small FastSAC on Pendulum-v1 that updates from step 50."""
    net = dict(net_arch=[32, 32])
    return FastSAC(
        "MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, buffer_size=500, policy_kwargs=net, seed=0, **kwargs
    )


def _saved_data(path):
    """The attributes SB3 pickled into a model zip (its ``data`` entry)."""
    with zipfile.ZipFile(path) as archive:
        return json.loads(archive.read("data"))


def test_manual_backward_as_an_argument_trains_as_set_on_the_model():
    built = _pendulum(manual_backward=True)
    built.learn(150)  # 100 updates; each model right after its construction: the same random streams
    set_later = _pendulum()
    set_later.manual_backward = True
    set_later.learn(150)
    assert built.manual_backward is True and built._manual_pass is not None  # the hand-written backward ran
    assert built._n_updates == set_later._n_updates == 100
    for (name, value), other in zip(built.policy.state_dict().items(), set_later.policy.state_dict().values(), strict=True):
        assert th.equal(value, other), name
    assert th.equal(built.log_ent_coef, set_later.log_ent_coef)
    assert _pendulum().manual_backward is False  # the default: autograd


@pytest.mark.parametrize("bad", ["fast", "true", 1, None])
def test_a_bad_manual_backward_is_refused_by_name_before_anything_is_built(monkeypatch, bad):
    from sb3_teampref.algorithms import builders

    def built(*args, **kwargs):
        raise AssertionError("built before manual_backward was checked")

    monkeypatch.setattr(SAC, "__init__", built)  # FastSAC: before SB3 makes the env
    monkeypatch.setattr(builders, "build_parts", built)  # TeamPbrlSAC: before its env and parts
    expected = re.escape(f"manual_backward must be False, True or 'compile', got {bad!r}")
    with pytest.raises(ValueError, match=expected):
        FastSAC("MlpPolicy", ENV_ID, manual_backward=bad)
    with pytest.raises(ValueError, match=expected):
        TeamPbrlSAC("MAHalfCheetah-v0", manual_backward=bad)


def test_manual_backward_is_saved_and_loaded_with_the_model(tmp_path):
    _pendulum(manual_backward=True).save(tmp_path / "manual.zip")
    assert _saved_data(tmp_path / "manual.zip")["_manual_backward"] is True
    loaded = FastSAC.load(tmp_path / "manual.zip", env=gym.make("Pendulum-v1"))
    assert loaded.manual_backward is True
    loaded.learn(60)
    assert loaded._manual_pass is not None  # the loaded model trains with it
    # SB3's load keywords change a saved attribute: this one through its check
    assert FastSAC.load(tmp_path / "manual.zip", manual_backward=False).manual_backward is False
    with pytest.raises(ValueError, match="got 'fast'"):
        FastSAC.load(tmp_path / "manual.zip", manual_backward="fast")
    team = TeamPbrlSAC("MAHalfCheetah-v0", manual_backward="compile", buffer_size=100, seed=0)
    team.save(tmp_path / "team.zip")
    team.env.close()
    loaded = TeamPbrlSAC.load(tmp_path / "team.zip")
    assert loaded.manual_backward == "compile"
    loaded.env.close()


def test_a_zip_saved_before_the_argument_loads_as_it_was_saved(tmp_path):
    # Before the argument, the value was a class attribute until set on the model: a zip of a
    # model never set holds no _manual_backward, one set by attribute holds it.
    never_set = _pendulum()
    del never_set.__dict__["_manual_backward"]
    never_set.save(tmp_path / "old.zip")
    assert "_manual_backward" not in _saved_data(tmp_path / "old.zip")
    assert FastSAC.load(tmp_path / "old.zip").manual_backward is False
    set_by_attribute = _pendulum()
    set_by_attribute.manual_backward = True
    set_by_attribute.save(tmp_path / "set.zip")
    assert FastSAC.load(tmp_path / "set.zip").manual_backward is True


def test_unsupported_policy_falls_back_to_sb3_train():
    model = FastSAC("MlpPolicy", ENV_ID, use_sde=True, learning_starts=50, batch_size=32, buffer_size=500, seed=0)
    model.learn(80)
    assert model._fast_view() is None
    assert model._n_updates > 0


@pytest.mark.parametrize(
    ("method", "fast_update", "manual_backward"),
    [("pebble", True, False), ("pebble", False, False), ("rune", True, False), ("pebble", True, True)],
)
def test_team_pbrl_sac_trains_with_and_without_fast_update(tiny_schedule, method, fast_update, manual_backward):
    # Through PEBBLE's pre-training (state-entropy rewards), the first session's critic reset
    # and, for RUNE, the bonus on sampled rewards.
    kwargs = dict(method=method, fast_update=fast_update, manual_backward=manual_backward, seed=0)
    model = TeamPbrlSAC("MAHalfCheetah-v0", **kwargs, **tiny_schedule)
    model.learn(400)
    assert model.feedback_sessions >= 1 and model._n_updates > 0
    if manual_backward:  # rebuilt on the reset critic, not the first one
        assert model._manual_pass is not None and model._manual_pass.is_current(model._fast_networks)
        assert model._manual_pass.critics[0][0][0] is model.critic.q_networks[0][0].weight
    if fast_update:
        assert model._fast_networks is not None and model._fast_networks.is_current(model.policy)  # rebuilt after the reset
        assert model.critic.optimizer.defaults["fused"]
    else:
        assert model._fast_networks is None
        assert not model.critic.optimizer.defaults["fused"]
    for param in model.policy.parameters():
        assert th.isfinite(param).all()
