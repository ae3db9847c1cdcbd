from sb3_teampref.rewards.reward_model import EnsembleLinear, RewardEnsemble
from sb3_teampref.rewards.state_entropy import RunningMeanStd, StateEntropyReward, knn_state_entropy
from sb3_teampref.rewards.surf import SurfConfig, crop_masks, pseudo_labels

__all__ = [
    "EnsembleLinear",
    "RewardEnsemble",
    "RunningMeanStd",
    "StateEntropyReward",
    "SurfConfig",
    "crop_masks",
    "knn_state_entropy",
    "pseudo_labels",
]
