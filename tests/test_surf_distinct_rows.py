"""Issue 36 item 3: SURF's reward training through each batch's distinct rows, with the same math.

The distinct-row passes (``train_reward_model(..., distinct=True)``, SURF's default) are checked
against the autograd passes (``distinct=False``, the computation as it was): the same loss,
accuracy, pseudo-label share and random draws, the same gradients, and after training the same
parameters. In float64 the two agree to 1e-10 (the math is the same; only the order of float
additions differs; the reported loss to its float32 sum); in float32 to 1e-5 (the trained
weights to 3e-5, a tenth of Adam's step). The segments are real: a MAHalfCheetah-v0 rollout in
a :class:`~sb3_teampref.TeamReplayBuffer`, drawn by its ``sample_segment_pairs`` as the
feedback callback draws them (they overlap, as SURF's unlabeled pairs do), labelled by the
true return.
The model starts from a few epochs of training, so that some of its pseudo-labels are kept and
some are not.
"""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from torch import nn

from sb3_teampref import PreferenceDataset, TeamReplayBuffer
from sb3_teampref.rewards.member_pass import MemberPass
from sb3_teampref.rewards.reward_model import RewardEnsemble
from sb3_teampref.rewards.surf import SurfConfig
from sb3_teampref.rewards.trainer import distinct_rows, train_reward_model

SURF = SurfConfig(tau=0.7)  # about a fifth of the started models' pseudo-labels are kept
LENGTH = 10  # labelled centre; stored 10 + 2 * 5


@pytest.fixture(scope="module")
def cheetah_buffer() -> TeamReplayBuffer:
    """600 real MAHalfCheetah-v0 steps, random AI actions and the oracle human."""
    env = gym.make("MAHalfCheetah-v0")
    buffer = TeamReplayBuffer(
        600, env.observation_space, env.action_space, device="cpu", action_split=env.get_wrapper_attr("action_split")
    )
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, info = env.step(action)
        buffer.add(obs[None], next_obs[None], action[None], np.array([reward]), np.array([terminated or truncated]), [info])
        obs = next_obs
    return buffer


def cheetah_pairs(buffer: TeamReplayBuffer, n_pairs: int, margin: int, seed: int, labelled: bool) -> PreferenceDataset:
    """Pairs drawn from the rollout, labelled by their centre's true return (some ties)."""
    pairs = buffer.sample_segment_pairs(n_pairs, LENGTH, np.random.default_rng(seed), margin=margin)
    data = PreferenceDataset(LENGTH + 2 * margin, 17, 6, margin)
    returns = pairs.centre().true_rewards.sum(-1)
    labels = (returns[:, 1] > returns[:, 0]).astype(np.float32)
    labels[::7] = 0.5
    data.add(pairs, labels if labelled else None, 0)
    return data


@pytest.fixture(scope="module")
def datasets(cheetah_buffer):
    """Labelled and unlabeled pairs with SURF's margin, labelled pairs without it (PEBBLE)."""
    return {
        "surf": (cheetah_pairs(cheetah_buffer, 150, SURF.crop, 0, True), cheetah_pairs(cheetah_buffer, 300, SURF.crop, 1, False)),
        "pebble": (cheetah_pairs(cheetah_buffer, 150, 0, 0, True), None),
    }


def as_dtype(data: PreferenceDataset | None, dtype) -> PreferenceDataset | None:
    if data is None or dtype == th.float32:
        return data
    data = copy.deepcopy(data)
    data.observations, data.joint_actions = data.observations.astype(np.float64), data.joint_actions.astype(np.float64)
    return data


@pytest.fixture(scope="module")
def started(datasets):
    """Each method's model after 3 epochs (autograd), in float32 and float64."""
    models = {}
    for method, (labelled, unlabeled) in datasets.items():
        surf = SURF if method == "surf" else None
        for dtype in (th.float32, th.float64):
            th.manual_seed(0)
            model = RewardEnsemble(17, 6, hidden_dim=64, batch_size=64).to(dtype)
            model.optimizer = th.optim.Adam(model.parameters(), lr=1e-3)
            train_reward_model(model, as_dtype(labelled, dtype), 3, 2.0, surf, as_dtype(unlabeled, dtype), distinct=False)
            models[method, dtype] = model
    return models


def train(datasets, started, method, distinct, lr, epochs, dtype=th.float32, net=None):
    """The started model trained on; its stats and the torch RNG state after."""
    surf = SURF if method == "surf" else None
    labelled, unlabeled = (as_dtype(d, dtype) for d in datasets[method])
    model = copy.deepcopy(started[method, dtype])
    if net is not None:
        model.net = net(model.net)
    model.optimizer = th.optim.Adam(model.parameters(), lr=lr)
    th.manual_seed(1)
    stats = train_reward_model(model, labelled, epochs, 2.0, surf, unlabeled, distinct=distinct)
    return model, stats, th.get_rng_state()


def assert_same_stats(new: dict, old: dict) -> None:
    """The same accuracy, pseudo-label share and epochs; the same loss up to its float32 sum (the
    trainer adds each batch's loss into a float32 total, the autograd passes micro-batch by
    micro-batch, the distinct rows member by member)."""
    assert new["loss"] == pytest.approx(old["loss"], rel=1e-6)
    assert {k: v for k, v in new.items() if k != "loss"} == {k: v for k, v in old.items() if k != "loss"}


def test_distinct_rows_finds_each_row_once(datasets):
    labelled, unlabeled = datasets["surf"]
    table, ids = distinct_rows(*((d.observations, d.joint_actions) for d in (labelled, unlabeled)))
    rows = [np.concatenate([d.observations, d.joint_actions], -1) for d in (labelled, unlabeled)]
    assert [i.shape for i in ids] == [(150, 2, 20), (300, 2, 20)]
    assert all(np.array_equal(table[i], r) for i, r in zip(ids, rows, strict=True))
    every_row = np.concatenate([r.reshape(-1, 23) for r in rows])
    assert len(table) == len(np.unique(every_row, axis=0)) <= 600 < len(every_row) / 5  # one rollout: shared rows


@pytest.mark.parametrize("method", ["surf", "pebble"])
def test_distinct_rows_give_autograds_losses_gradients_and_trained_parameters_in_float64(datasets, started, method):
    # lr 0: every batch at the same weights, so the losses and the last batch's gradients must agree
    runs = [train(datasets, started, method, d, 0.0, 2, th.float64) for d in (False, True)]
    (old, old_stats, old_rng), (new, new_stats, new_rng) = runs
    assert_same_stats(new_stats, old_stats)
    assert th.equal(old_rng, new_rng)  # the same random draws
    if method == "surf":
        assert 0.1 < new_stats["pseudo_label_share"] == old_stats["pseudo_label_share"] < 0.9
    for p, q in zip(old.parameters(), new.parameters(), strict=True):
        assert p.grad.abs().max() > 0
        np.testing.assert_allclose(q.grad.numpy(), p.grad.numpy(), rtol=1e-10, atol=1e-10 * p.grad.abs().max().item())
    # training: the same parameters after 4 epochs
    (old, old_stats, _), (new, new_stats, _) = (train(datasets, started, method, d, 3e-4, 4, th.float64) for d in (False, True))
    assert_same_stats(new_stats, old_stats)
    for p, q in zip(old.parameters(), new.parameters(), strict=True):
        np.testing.assert_allclose(q.detach().numpy(), p.detach().numpy(), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("method", ["surf", "pebble"])
def test_distinct_rows_give_autograds_losses_gradients_and_trained_parameters_in_float32(datasets, started, method):
    (old, old_stats, _), (new, new_stats, _) = (train(datasets, started, method, d, 0.0, 2) for d in (False, True))
    assert new_stats["loss"] == pytest.approx(old_stats["loss"], rel=1e-5)
    assert new_stats["accuracy"] == old_stats["accuracy"]
    assert new_stats.get("pseudo_label_share") == old_stats.get("pseudo_label_share")
    for p, q in zip(old.parameters(), new.parameters(), strict=True):
        np.testing.assert_allclose(q.grad.numpy(), p.grad.numpy(), rtol=1e-5, atol=1e-5 * p.grad.abs().max().item())
    (old, old_stats, _), (new, new_stats, _) = (train(datasets, started, method, d, 3e-4, 4) for d in (False, True))
    assert new_stats["loss"] == pytest.approx(old_stats["loss"], rel=1e-5)
    # after training, rounding can flip a near-tie pair's prediction: a pair or two of the ~380 judged
    assert new_stats["accuracy"] == pytest.approx(old_stats["accuracy"], abs=0.006)
    # Adam's first steps are sign-like (up to lr = 3e-4 each): float32 rounding moves a weight whose
    # gradient is near 0 by a share of lr, so the weights agree to 1e-5 relative, 3e-5 (lr / 10) absolute
    for p, q in zip(old.parameters(), new.parameters(), strict=True):
        np.testing.assert_allclose(q.detach().numpy(), p.detach().numpy(), rtol=1e-5, atol=3e-5)


def test_surf_defaults_to_distinct_rows_and_pebble_keeps_its_computation_bit_for_bit(datasets, started):
    surf_default, surf_distinct = (train(datasets, started, "surf", d, 3e-4, 1)[0] for d in (None, True))
    pebble_default, pebble_autograd = (train(datasets, started, "pebble", d, 3e-4, 1)[0] for d in (None, False))
    for a, b in ((surf_default, surf_distinct), (pebble_default, pebble_autograd)):
        assert all(th.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True))


def test_member_pass_is_the_members_autograd_forward_and_backward():
    th.manual_seed(0)
    model = RewardEnsemble(17, 6, ensemble_size=2).double()
    x = th.randn(500, 23, dtype=th.float64)
    rows, grad = th.tensor([3, 7, 8, 100, 499]), th.randn(5, dtype=th.float64)
    member_pass = MemberPass(model, chunk_rows=3)  # chunks smaller than the rows
    rewards = member_pass.forward(1, x)
    member_pass.backward(1, rows, grad)
    fast = [p.grad.clone() for p in model.parameters()]
    model.zero_grad()
    reference = model(x.expand(2, -1, -1))
    (reference[1, rows] * grad).sum().backward()
    np.testing.assert_allclose(rewards.numpy(), reference[1].detach().numpy(), rtol=1e-12)
    for p, g in zip(model.parameters(), fast, strict=True):
        assert not g[0].any()  # the other member has no gradient
        np.testing.assert_allclose(g.numpy(), p.grad.numpy(), rtol=1e-10, atol=1e-14)


def test_other_nets_keep_autograd_unless_distinct_rows_are_asked_for(datasets, started):
    def with_relu(net: nn.Sequential) -> nn.Sequential:
        return nn.Sequential(*(nn.ReLU() if isinstance(layer, nn.LeakyReLU) else layer for layer in net))

    assert MemberPass.supports(RewardEnsemble(17, 6))
    model = RewardEnsemble(17, 6)
    model.net = with_relu(model.net)
    assert not MemberPass.supports(model)
    assert train(datasets, started, "surf", None, 3e-4, 1, net=with_relu)[1]["epochs"] == 1  # autograd
    with pytest.raises(ValueError, match="distinct=True needs a net of EnsembleLinear, LeakyReLU and Tanh layers"):
        train(datasets, started, "surf", True, 3e-4, 1, net=with_relu)
