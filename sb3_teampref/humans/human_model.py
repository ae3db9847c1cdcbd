"""``HumanModel``: a behaviour-cloned model of the human, to stand in once access ends.

With ``human_after_budget="bc"`` a team keeps a learned human after the access budget ``H_B``
is spent, instead of the paper's uniform random actions (section 6.4). The model is a small MLP
``obs -> human action`` regressed with a mean squared error on the replay buffer's
oracle-sourced pairs (every observation the real human policy acted on, with its action):
:class:`~sb3_teampref.algorithms.reward_model_callback.RewardModelCallback` refits it at every
feedback session while access lasts and a last time right before the first step without access;
from that step on it acts for the human (``info["human_source"] == "model"``).

**Human Flexibility.** With several human policies (one drawn per episode) one model covers the
mixture: the observation does not say which policy acts, so the MSE minimiser is, per state,
the *mean* of the policies' actions weighted by how often each visits that state. Where the
policies agree this is each of them; where they differ (e.g. two gaits) it is their average,
which may be no policy's action, and it is deterministic: the spread of the mixture is lost.

A fit warm-starts from the previous one (the network and its Adam state carry over) and runs a
fixed number of gradient steps on minibatches; the observation normaliser is re-estimated from
the training pairs at every fit. The held-out pairs are whole blocks of consecutive time steps
(about ``holdout_share`` of them), fixed by each pair's time index, so consecutive, nearly equal
states do not sit on both sides of the split and the held-out error is not optimistic.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn

__all__ = ["HumanModel", "HumanModelFit", "holdout_mask"]


def holdout_mask(time_index: np.ndarray, share: float = 0.1, max_block: int = 50) -> np.ndarray:
    """Which pairs to hold out: every ``round(1 / share)``-th block of consecutive time steps.

    Blocks are ``max_block`` steps long, shorter for little data (at least 20 blocks), and the
    first block is always for training. With fewer than 10 distinct time steps nothing is held
    out.

    :param time_index: each pair's time step (e.g. its chronological rank in the buffer); pairs
        of several envs at the same time step fall on the same side.
    :param share: about the share of time steps held out, in ``(0, 0.5]``.
    :param max_block: the longest block, in time steps.
    :return: a boolean mask, ``True`` for held-out pairs.
    """
    if not 0.0 < share <= 0.5:
        raise ValueError(f"holdout share must be in (0, 0.5], got {share!r}")
    time_index = np.asarray(time_index, dtype=np.int64)
    span = int(time_index.max()) - int(time_index.min()) + 1 if len(time_index) else 0
    if span < 10:
        return np.zeros(len(time_index), dtype=bool)
    block = max(1, min(max_block, span // 20))
    every = max(2, round(1.0 / share))
    blocks = (time_index - time_index.min()) // block
    return blocks % every == every - 1


@dataclass(frozen=True)
class HumanModelFit:
    """The outcome of one :meth:`HumanModel.fit`.

    :param train_mse: mean squared error per action dimension on the training pairs, after the fit.
    :param holdout_mse: the same on the held-out pairs (NaN when none are held out).
    :param n_train: training pairs.
    :param n_holdout: held-out pairs.
    :param gradient_steps: gradient steps of this fit.
    """

    train_mse: float
    holdout_mse: float
    n_train: int
    n_holdout: int
    gradient_steps: int


class HumanModel(nn.Module):
    """An MLP model of the human's policy, ``obs -> human action``, fitted by behaviour cloning.

    :param obs_dim: size of the (flat) observation.
    :param action_space: the human's action box (``TeamEnv.human_action_space``); predictions
        are clipped to it.
    :param net_arch: hidden layer widths (ReLU).
    :param learning_rate: Adam learning rate.
    :param batch_size: pairs per gradient step.
    :param gradient_steps: gradient steps per :meth:`fit`.
    :param holdout_share: about the share of pairs held out to measure the error.
    :param device: torch device.
    :param seed: seed of the minibatch draws (the weights follow torch's global seed, as SB3's).
    """

    def __init__(
        self,
        obs_dim: int,
        action_space: spaces.Box,
        net_arch: Sequence[int] = (256, 256),
        learning_rate: float = 1e-3,
        batch_size: int = 256,
        gradient_steps: int = 1000,
        holdout_share: float = 0.1,
        device: th.device | str = "cpu",
        seed: int | None = None,
    ):
        super().__init__()
        if not isinstance(action_space, spaces.Box):
            raise TypeError(f"HumanModel needs the human's Box action space, got {action_space}")
        for name, value in (("obs_dim", obs_dim), ("batch_size", batch_size), ("gradient_steps", gradient_steps)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise ValueError(f"HumanModel {name} must be a positive integer, got {value!r}")
        if not list(net_arch) or any(isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w <= 0 for w in net_arch):
            raise ValueError(f"HumanModel net_arch must list positive layer widths, got {net_arch!r}")
        if not (isinstance(learning_rate, (int, float)) and learning_rate > 0):
            raise ValueError(f"HumanModel learning_rate must be a positive number, got {learning_rate!r}")
        holdout_mask(np.arange(0), holdout_share)  # checks the share
        self.obs_dim = int(obs_dim)
        self.action_dim = int(np.prod(action_space.shape))
        self.action_space = action_space
        self.batch_size, self.gradient_steps = int(batch_size), int(gradient_steps)
        self.holdout_share = float(holdout_share)
        sizes = [self.obs_dim, *[int(w) for w in net_arch]]
        layers: list[nn.Module] = []
        for n_in, n_out in itertools.pairwise(sizes):
            layers += [nn.Linear(n_in, n_out), nn.ReLU()]
        self.net = nn.Sequential(*layers, nn.Linear(sizes[-1], self.action_dim))
        # Kept in the state dict, so a saved model predicts the same and knows it was fitted.
        self.register_buffer("obs_mean", th.zeros(self.obs_dim))
        self.register_buffer("obs_std", th.ones(self.obs_dim))
        self.register_buffer("action_low", th.as_tensor(action_space.low, dtype=th.float32).reshape(-1))
        self.register_buffer("action_high", th.as_tensor(action_space.high, dtype=th.float32).reshape(-1))
        self.register_buffer("n_fits", th.zeros((), dtype=th.long))
        self.device = th.device(device)
        self.to(self.device)
        self.optimizer = th.optim.Adam(self.net.parameters(), lr=float(learning_rate))
        self.rng = np.random.default_rng(seed)

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` ran at least once (kept through save and load)."""
        return int(self.n_fits) > 0

    def forward(self, obs: th.Tensor) -> th.Tensor:
        """Unclipped predicted human actions of a batch of observations."""
        return self.net((obs - self.obs_mean) / self.obs_std)

    @th.no_grad()
    def predict(self, obs: np.ndarray) -> np.ndarray:
        """Predicted human actions, clipped to the human's box.

        :param obs: one observation ``(obs_dim,)`` or a batch ``(n, obs_dim)``.
        :return: ``(action_dim,)`` or ``(n, action_dim)``, float32, as the input is one or a batch.
        """
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs.reshape(len(obs), -1)
        if batch.shape[1] != self.obs_dim:
            raise ValueError(f"HumanModel.predict takes observations of size {self.obs_dim}, got shape {obs.shape}")
        out = self(th.as_tensor(batch, device=self.device))
        out = th.maximum(th.minimum(out, self.action_high), self.action_low).cpu().numpy()
        return out[0] if single else out

    def mse(self, obs: np.ndarray, actions: np.ndarray) -> float:
        """Mean squared error per action dimension of :meth:`predict` on some pairs (NaN for none)."""
        if len(obs) == 0:
            return float("nan")
        return float(np.mean((self.predict(obs) - np.asarray(actions, dtype=np.float32).reshape(len(obs), -1)) ** 2))

    def fit(self, obs: np.ndarray, actions: np.ndarray, time_index: np.ndarray | None = None) -> HumanModelFit:
        """Regress the human's actions on the observations (MSE), warm-started; hold out blocks.

        :param obs: observations the human acted on, ``(n, obs_dim)``.
        :param actions: the human's actions, ``(n, action_dim)``.
        :param time_index: each pair's time step, for the held-out blocks (:func:`holdout_mask`);
            ``None``: the pairs' order.
        :raises ValueError: for no pairs or mismatched shapes.
        """
        obs = np.asarray(obs, dtype=np.float32).reshape(len(obs), -1)
        actions = np.asarray(actions, dtype=np.float32).reshape(len(actions), -1)
        if len(obs) == 0:
            raise ValueError("HumanModel.fit got no (observation, human action) pairs: there is nothing to clone")
        if len(actions) != len(obs) or obs.shape[1] != self.obs_dim or actions.shape[1] != self.action_dim:
            raise ValueError(
                f"HumanModel.fit takes (n, {self.obs_dim}) observations and (n, {self.action_dim}) actions, "
                f"got {obs.shape} and {actions.shape}"
            )
        held = holdout_mask(np.arange(len(obs)) if time_index is None else time_index, self.holdout_share)
        train_obs, train_actions = obs[~held], actions[~held]
        mean, std = train_obs.mean(axis=0), train_obs.std(axis=0)
        self.obs_mean.copy_(th.as_tensor(mean))
        self.obs_std.copy_(th.as_tensor(np.where(std > 1e-6, std, 1.0)))
        x = th.as_tensor(train_obs, device=self.device)
        y = th.as_tensor(train_actions, device=self.device)
        self.train()
        for _ in range(self.gradient_steps):
            idx = th.as_tensor(self.rng.integers(len(x), size=min(self.batch_size, len(x))), device=self.device)
            loss = nn.functional.mse_loss(self(x[idx]), y[idx])
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
        self.eval()
        self.n_fits += 1
        return HumanModelFit(
            train_mse=self.mse(train_obs, train_actions),
            holdout_mse=self.mse(obs[held], actions[held]),
            n_train=len(train_obs),
            n_holdout=int(held.sum()),
            gradient_steps=self.gradient_steps,
        )

    def extra_repr(self) -> str:
        return f"obs_dim={self.obs_dim}, action_dim={self.action_dim}, fits={int(self.n_fits)}"
