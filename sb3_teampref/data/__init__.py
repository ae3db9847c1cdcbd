from sb3_teampref.data.buffers import RewardFn, TeamReplayBuffer
from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs

__all__ = ["PreferenceDataset", "RewardFn", "SegmentPairs", "TeamReplayBuffer"]
