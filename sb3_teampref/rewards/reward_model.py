"""The preference-learned reward model: PEBBLE's ensemble of MLPs (Lee et al. 2021).

Each member maps ``concat(obs, joint_action)`` through 3 x [Linear(256) + LeakyReLU] to one
``tanh`` output. The members are trained with the Bradley-Terry cross-entropy over the sums of
predicted rewards on the two segments of a labelled pair; each member draws its own shuffle of
the labels, and one Adam optimises all members (as B-Pref does): see
:mod:`~sb3_teampref.rewards.trainer`. The members are stored as
stacked weights so the whole ensemble runs as one batched matmul per layer, which is exactly
equivalent to separate MLPs but several times faster on a CPU.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_teampref.data.preferences import PreferenceDataset
from sb3_teampref.rewards.surf import SurfConfig
from sb3_teampref.rewards.trainer import train_reward_model

__all__ = ["EnsembleLinear", "RewardEnsemble"]


class EnsembleLinear(nn.Module):
    """``n_members`` independent linear layers applied to ``(n_members, batch, in)`` inputs.

    Each member is initialised like ``nn.Linear``.
    """

    def __init__(self, n_members: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(th.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(th.empty(n_members, 1, out_features))
        # nn.Linear's default init (kaiming_uniform with a=sqrt(5)) is U(-1/sqrt(in), 1/sqrt(in)).
        bound = 1.0 / math.sqrt(in_features)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return th.baddbmm(self.bias, x, self.weight)


class RewardEnsemble(nn.Module):
    """Ensemble reward model ``r_hat(s, a_joint)`` trained from segment preferences.

    Every method takes the joint actions; with ``reads_actions=False`` the members read the
    observation only (``r_hat(s)``) and the actions are checked but not used.

    :param obs_dim: size of the (flat) observation.
    :param action_dim: size of the joint action (human + AI).
    :param ensemble_size: number of members (PEBBLE: 3).
    :param hidden_dim: width of each hidden layer (PEBBLE: 256).
    :param n_hidden_layers: number of hidden layers (PEBBLE: 3).
    :param learning_rate: Adam learning rate (PEBBLE: 3e-4).
    :param batch_size: labelled pairs per gradient step (PEBBLE: 128).
    :param device: torch device.
    :param reads_actions: the members read ``(s, a_joint)`` (PEBBLE, B-Pref) or, if ``False``,
        ``s`` alone (a reward that is a function of the state, as MA Highway's Table 5 is).
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        ensemble_size: int = 3,
        hidden_dim: int = 256,
        n_hidden_layers: int = 3,
        learning_rate: float = 3e-4,
        batch_size: int = 128,
        device: th.device | str = "cpu",
        reads_actions: bool = True,
    ):
        super().__init__()
        if ensemble_size < 1:
            raise ValueError(f"ensemble_size must be >= 1, got {ensemble_size}")
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        self.ensemble_size = int(ensemble_size)
        self.batch_size = int(batch_size)
        self.learning_rate = float(learning_rate)
        self.reads_actions = bool(reads_actions)
        #: The width of a member's input row (:meth:`input_rows`).
        self.input_dim = self.obs_dim + (self.action_dim if self.reads_actions else 0)
        sizes = [self.input_dim] + [hidden_dim] * n_hidden_layers
        layers: list[nn.Module] = []
        for n_in, n_out in itertools.pairwise(sizes):
            layers += [EnsembleLinear(ensemble_size, n_in, n_out), nn.LeakyReLU()]
        layers += [EnsembleLinear(ensemble_size, sizes[-1], 1), nn.Tanh()]
        self.net = nn.Sequential(*layers)
        self.device = th.device(device)
        self.to(self.device)
        self.optimizer = th.optim.Adam(self.parameters(), lr=self.learning_rate)

    # ------------------------------------------------------------------ prediction
    def forward(self, inputs: th.Tensor) -> th.Tensor:
        """Per-member rewards: ``(ensemble, batch, obs+act) -> (ensemble, batch)``."""
        return self.net(inputs).squeeze(-1)

    def input_rows(self, obs: Any, joint_actions: Any) -> Any:
        """The members' input, ``(..., input_dim)``: ``concat(obs, joint_action)``, or the
        observations alone when the model does not read actions (numpy arrays or tensors).

        :param obs: observations, ``(..., obs_dim)``.
        :param joint_actions: joint actions, ``(..., action_dim)``.
        """
        if not self.reads_actions:
            return obs
        if isinstance(obs, th.Tensor):
            return th.cat([obs, joint_actions], dim=-1)
        return np.concatenate([obs, joint_actions], axis=-1)

    def check_inputs(self, obs: np.ndarray, joint_actions: np.ndarray) -> None:
        """Raise a ``ValueError`` naming the expected widths unless the shapes fit the model.

        :param obs: observations, shape ``(*batch, obs_dim)``.
        :param joint_actions: joint actions, shape ``(*batch, action_dim)``.
        """
        obs_shape, action_shape = np.shape(obs), np.shape(joint_actions)
        if not action_shape or action_shape[-1] != self.action_dim:
            raise ValueError(
                f"The reward model wants the joint action (human + AI, in the base env's order) of width "
                f"{self.action_dim}, got actions of shape {action_shape}; an AI action alone becomes a joint "
                f"one with model.action_split.merge(ai_action, human_action)"
            )
        if not obs_shape or obs_shape[-1] != self.obs_dim:
            raise ValueError(f"The reward model wants observations of width {self.obs_dim}, got shape {obs_shape}")
        if obs_shape[:-1] != action_shape[:-1]:
            raise ValueError(f"observations {obs_shape} and joint actions {action_shape} differ in their batch shape")

    #: Rows per forward pass in predictions: the ensemble's activations of a chunk stay in the cache.
    predict_chunk = 8192
    #: Up to this many rows (a new transition per env) a CPU model predicts through numpy: no
    #: torch dispatch, about half the time per call (``benchmarks/reward_speed.py``).
    numpy_max_rows = 64

    def _numpy_forward(self, x: np.ndarray) -> np.ndarray | None:
        """:meth:`_inference_forward` in numpy on the parameters' memory, ``None`` for a layer it
        does not know."""
        layers = list(self.net)
        first = layers[0]
        w, b = first.weight.detach().numpy(), first.bias.detach().numpy()
        E, n_in, n_out = w.shape
        h = (x @ w.transpose(1, 0, 2).reshape(n_in, E * n_out) + b.reshape(1, E * n_out)).reshape(-1, E, n_out)
        h = h.transpose(1, 0, 2)
        for layer in layers[1:]:
            if isinstance(layer, EnsembleLinear):
                h = h @ layer.weight.detach().numpy() + layer.bias.detach().numpy()
            elif isinstance(layer, nn.LeakyReLU):
                slope = np.float32(layer.negative_slope)
                h = np.maximum(h, h * slope) if 0 <= slope <= 1 else np.where(h > 0, h, h * slope)
            elif isinstance(layer, nn.Tanh):
                h = np.tanh(h)
            else:
                return None
        return h[..., 0]

    def _inference_forward(self, x: th.Tensor) -> th.Tensor:
        """``(batch, obs+act)`` rows shared by every member -> ``(ensemble, batch)``, no autograd.

        The same layers as :meth:`forward`, but the first one is one ``addmm`` with the members'
        weights side by side (the input is the same for all) and the activations are in place.
        """
        layers = list(self.net)
        first = layers[0]
        E, n_in, n_out = first.weight.shape
        h = th.addmm(first.bias.reshape(1, E * n_out), x, first.weight.transpose(0, 1).reshape(n_in, E * n_out))
        h = h.view(-1, E, n_out).transpose(0, 1)  # (E, batch, out), a view
        for layer in layers[1:]:
            if isinstance(layer, EnsembleLinear):
                h = th.baddbmm(layer.bias, h, layer.weight)
            elif isinstance(layer, nn.LeakyReLU):
                h = nn.functional.leaky_relu(h, layer.negative_slope, inplace=True)
            elif isinstance(layer, nn.Tanh):
                h = h.tanh_()
            else:
                h = layer(h)
        return h.squeeze(-1)

    def _predict_np(self, obs: np.ndarray, joint_actions: np.ndarray, stats: bool) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Every member's reward ``(E, *batch)``, or with ``stats`` the ensemble's mean and std
        (``ddof=0``), chunk by chunk in :attr:`predict_chunk` rows."""
        self.check_inputs(obs, joint_actions)
        obs, joint_actions = np.asarray(obs, dtype=np.float32), np.asarray(joint_actions, dtype=np.float32)
        lead = obs.shape[:-1]
        x = self.input_rows(obs, joint_actions).reshape(-1, self.input_dim)
        n = x.shape[0]
        members = self._numpy_forward(x) if n <= self.numpy_max_rows and self.device.type == "cpu" else None
        if members is not None:
            if stats:
                return members.mean(axis=0).reshape(lead), members.std(axis=0).reshape(lead)
            return members.reshape(self.ensemble_size, *lead)
        x = th.from_numpy(x)
        out = th.empty((2, n) if stats else (self.ensemble_size, n), dtype=th.float32)
        with th.inference_mode():
            for i in range(0, n, self.predict_chunk):
                members = self._inference_forward(x[i : i + self.predict_chunk].to(self.device))
                if stats:
                    std, mean = th.std_mean(members, dim=0, correction=0)
                    out[0, i : i + self.predict_chunk], out[1, i : i + self.predict_chunk] = mean, std
                else:
                    out[:, i : i + self.predict_chunk] = members
        result = out.numpy()
        if stats:
            return result[0].reshape(lead), result[1].reshape(lead)
        return result.reshape(self.ensemble_size, *lead)

    def _members_np(self, obs: np.ndarray, joint_actions: np.ndarray) -> np.ndarray:
        return self._predict_np(obs, joint_actions, stats=False)

    def predict_members(self, obs: np.ndarray, joint_actions: np.ndarray) -> np.ndarray:
        """Every member's reward for a batch: shape ``(ensemble_size, *batch)``."""
        return self._members_np(obs, joint_actions)

    def predict(self, obs: np.ndarray, joint_actions: np.ndarray) -> np.ndarray:
        """The learned reward (ensemble mean) for a batch of ``(obs, joint_action)``.

        :param obs: observations, shape ``(*batch, obs_dim)``.
        :param joint_actions: joint actions (human + AI, in the base env's order),
            shape ``(*batch, action_dim)``.
        :return: rewards of shape ``batch``.
        """
        return self._predict_np(obs, joint_actions, stats=True)[0]

    def predict_mean_std(self, obs: np.ndarray, joint_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ensemble mean and std (across members, ``ddof=0`` as RUNE) of the reward, batch in,
        batch out; one forward pass for both."""
        return self._predict_np(obs, joint_actions, stats=True)

    def preference_probabilities(self, obs: np.ndarray, joint_actions: np.ndarray) -> np.ndarray:
        """Per-member ``P[segment 1 preferred]`` for segment pairs.

        :param obs: shape ``(n_pairs, 2, segment_length, obs_dim)``.
        :param joint_actions: shape ``(n_pairs, 2, segment_length, action_dim)``.
        :return: shape ``(ensemble_size, n_pairs)``.
        """
        returns = self._members_np(obs, joint_actions).sum(axis=-1)  # (E, n, 2)
        return 1.0 / (1.0 + np.exp(returns[..., 0] - returns[..., 1]))

    # ------------------------------------------------------------------ training
    def step_rewards(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """``(E, B, 2, T, d)`` segment pairs -> ``(E, B, 2, T)`` per-step rewards of each member."""
        E, B, two, T, _ = obs.shape
        x = self.input_rows(obs, acts).reshape(E, B * two * T, -1)
        return self(x).reshape(E, B, two, T)

    def train_on(
        self,
        preferences: PreferenceDataset,
        max_epochs: int = 50,
        early_stop_accuracy: float = 0.97,
        surf: SurfConfig | None = None,
        unlabeled: PreferenceDataset | None = None,
    ) -> dict[str, Any]:
        """Train on the labelled pairs: :func:`~sb3_teampref.rewards.trainer.train_reward_model`
        with this model (PEBBLE; SURF with ``surf`` and ``unlabeled``)."""
        return train_reward_model(self, preferences, max_epochs, early_stop_accuracy, surf, unlabeled)
