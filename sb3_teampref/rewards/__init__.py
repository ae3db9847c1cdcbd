from sb3_teampref.rewards.learned_reward_env import LearnedRewardWrapper
from sb3_teampref.rewards.reward_model import EnsembleLinear, RewardEnsemble
from sb3_teampref.rewards.reward_source import REWARD_PHASES, RewardSource
from sb3_teampref.rewards.state_entropy import RunningMeanStd, StateEntropyReward, knn_state_entropy
from sb3_teampref.rewards.surf import SurfConfig, crop_masks, pseudo_labels, surf_unlabeled_loss
from sb3_teampref.rewards.trainer import bradley_terry_loss, train_reward_model

__all__ = [
    "REWARD_PHASES",
    "EnsembleLinear",
    "LearnedRewardWrapper",
    "RewardEnsemble",
    "RewardSource",
    "RunningMeanStd",
    "StateEntropyReward",
    "SurfConfig",
    "bradley_terry_loss",
    "crop_masks",
    "knn_state_entropy",
    "pseudo_labels",
    "surf_unlabeled_loss",
    "train_reward_model",
]
