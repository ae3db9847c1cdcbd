"""What the replay buffer asks of the reward SAC sees: the reward function and the reward source.

:class:`~sb3_teampref.data.buffers.TeamReplayBuffer` writes learned rewards with a
:data:`RewardFn` and turns stored rewards into sampled ones through its ``reward_source``, any
object of :class:`RewardSourceProtocol`; :class:`~sb3_teampref.rewards.reward_source.RewardSource`
is the one the reward-model callback sets. Defined here, below ``data`` and ``rewards``, so that
the buffer needs nothing from ``rewards``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

__all__ = ["RewardFn", "RewardSourceProtocol", "split_mean_std"]

#: ``reward_fn(obs, joint_actions) -> rewards`` or ``-> (rewards, stds)``, batch in, batch out
#: (e.g. ``reward_model.predict`` or ``reward_model.predict_mean_std``).
RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray | tuple[np.ndarray, np.ndarray]]


def split_mean_std(out: np.ndarray | tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray | None]:
    """A :data:`RewardFn`'s output as ``(rewards, stds)``, ``stds`` ``None`` for a plain reward.

    :param out: the rewards, or the ``(rewards, stds)`` pair.
    :return: the rewards and the stds (``None`` when ``out`` has none).
    """
    return (out[0], out[1]) if isinstance(out, tuple) else (out, None)


class RewardSourceProtocol(Protocol):
    """The reward source of a :class:`~sb3_teampref.data.buffers.TeamReplayBuffer`.

    The buffer calls :meth:`transition_rewards` when it adds a transition and, when SAC samples
    a batch, :meth:`entropy_rewards` while :attr:`uses_state_entropy` is true, else
    :meth:`sample_rewards`.
    """

    @property
    def uses_state_entropy(self) -> bool:
        """Whether a sampled batch's rewards come from its raw states (PEBBLE's pre-training)."""
        ...

    def transition_rewards(self, obs: np.ndarray, joint_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None] | None:
        """The learned reward (and std) of new transitions; ``None``: store zeros."""
        ...

    def sample_rewards(self, rewards: np.ndarray, stds: np.ndarray) -> np.ndarray:
        """A sampled batch's rewards from its stored learned rewards and stds."""
        ...

    def entropy_rewards(self, raw_samples: Any) -> Any:
        """A sampled batch's rewards from its raw states."""
        ...
