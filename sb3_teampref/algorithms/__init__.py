from sb3_teampref.algorithms.reward_model_callback import RewardModelCallback
from sb3_teampref.algorithms.team_pbrl_sac import PBRL_DEFAULTS, TeamPbrlSAC

__all__ = ["PBRL_DEFAULTS", "RewardModelCallback", "TeamPbrlSAC"]
