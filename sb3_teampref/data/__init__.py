from sb3_teampref.data.buffers import NoSegmentError, RewardFn, TeamReplayBuffer
from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs

__all__ = ["NoSegmentError", "PreferenceDataset", "RewardFn", "SegmentPairs", "TeamReplayBuffer"]
