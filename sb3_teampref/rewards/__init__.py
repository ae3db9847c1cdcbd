from sb3_teampref.rewards.reward_model import EnsembleLinear, RewardEnsemble
from sb3_teampref.rewards.state_entropy import RunningMeanStd, StateEntropyReward, knn_state_entropy

__all__ = ["EnsembleLinear", "RewardEnsemble", "RunningMeanStd", "StateEntropyReward", "knn_state_entropy"]
