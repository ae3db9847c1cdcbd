from sb3_teampref.algorithms.fast_sac import FastSAC
from sb3_teampref.algorithms.pbrl_config import PbrlConfig
from sb3_teampref.algorithms.reward_model_callback import RewardModelCallback
from sb3_teampref.algorithms.team_pbrl_sac import METHODS, PBRL_DEFAULTS, TeamPbrlSAC

__all__ = ["METHODS", "PBRL_DEFAULTS", "FastSAC", "PbrlConfig", "RewardModelCallback", "TeamPbrlSAC"]
