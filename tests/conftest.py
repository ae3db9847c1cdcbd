import pytest
import torch as th

import sb3_teampref  # noqa: F401  (registers the team envs)

# Tiny networks: one thread is faster and keeps parallel test runs from oversubscribing.
th.set_num_threads(1)


@pytest.fixture
def tiny_schedule():
    """A PEBBLE schedule small enough for a test: sessions every 300 steps, on SAC networks of
    2 x 32 (learn(900) on MAHalfCheetah: 10 CPU s against 18 with SB3's 2 x 256)."""
    return dict(
        policy_kwargs=dict(net_arch=[32, 32]),
        learning_starts=100,
        unsupervised_steps=200,
        feedback_freq=300,
        queries_per_session=8,
        max_labels=32,
        segment_length=20,
        reset_critic_updates=10,
        batch_size=64,
        buffer_size=5000,
    )


#: A grid cell's PbRL schedule for tests: MAHopper teams fall within tens of steps, so
#: evaluations are short; sessions every 100 steps from step 200, 12 labels; SAC networks of
#: 2 x 32 (a zoo string, as in a spec).
TINY_GRID_PARAMS = dict(
    policy_kwargs="dict(net_arch=[32, 32])",
    learning_starts=100,
    unsupervised_steps=100,
    feedback_freq=100,
    queries_per_session=4,
    max_labels=12,
    segment_length=10,
    reset_critic_updates=5,
    batch_size=32,
)
