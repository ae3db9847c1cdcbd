"""What every layer may import: the team's action split, the info keys and the reward-source protocol.

The package's bottom layer (``setup.cfg``'s ``[importlinter]`` contract): it imports no other
folder of ``sb3_teampref``, so that the env, the replay buffer, the reward model and the human
policies agree on these types without importing one another. Users import the same names from
where they always did (``sb3_teampref.ActionSplit``, ``sb3_teampref.envs.team_env``,
``sb3_teampref.rewards.reward_source``).
"""

from sb3_teampref.common.reward_protocol import RewardFn, RewardSourceProtocol, split_mean_std
from sb3_teampref.common.team import (
    HUMAN_SOURCE_MODEL,
    HUMAN_SOURCE_NONE,
    HUMAN_SOURCE_ORACLE,
    HUMAN_SOURCE_RANDOM,
    INFO_ABSORBING,
    ActionSplit,
)

__all__ = [
    "HUMAN_SOURCE_MODEL",
    "HUMAN_SOURCE_NONE",
    "HUMAN_SOURCE_ORACLE",
    "HUMAN_SOURCE_RANDOM",
    "INFO_ABSORBING",
    "ActionSplit",
    "RewardFn",
    "RewardSourceProtocol",
    "split_mean_std",
]
