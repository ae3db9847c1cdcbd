"""``recent_batch_share``: QPA's hybrid experience replay (Hu et al., ICLR 2024; ``her_ratio``),
a share of each SAC batch from the most recent transitions, the rest uniform over the buffer."""

import pickle
import warnings

import numpy as np
import pytest
from stable_baselines3.common.buffers import ReplayBuffer

from sb3_teampref import TeamPbrlSAC, TeamReplayBuffer
from sb3_teampref.algorithms.pbrl_config import PbrlConfig
from sb3_teampref.experiments.cell import cell_hyperparams
from sb3_teampref.experiments.spec import load_spec

BUFFER_SIZE, WINDOW, BATCH = 200, 50, 64


def filled_model(n_steps: int, optimize_memory_usage: bool = False, **settings) -> TeamPbrlSAC:
    """A TeamPbrlSAC on MAHalfCheetah whose buffer of 200 holds ``n_steps`` random steps, stored by
    SB3's own rollout collection (no gradient step: ``learning_starts`` is never reached)."""
    extra = dict(optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False})
    model = TeamPbrlSAC(
        "MAHalfCheetah",
        seed=0,
        buffer_size=BUFFER_SIZE,
        learning_starts=10_000,
        policy_kwargs=dict(net_arch=[32, 32]),
        **(extra if optimize_memory_usage else {}),
        **settings,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the run ends before the first feedback session
        model.learn(n_steps)
    return model


def sampled_positions(buffer, n_batches: int, batch_size: int = BATCH) -> np.ndarray:
    """``(n_batches, batch_size)`` buffer positions of sampled transitions, found by their
    observation (every stored MuJoCo state is distinct)."""
    index = {row.tobytes(): p for p, row in enumerate(buffer.observations[:, 0]) if row.any()}
    batches = [buffer.sample(batch_size).observations.numpy() for _ in range(n_batches)]
    return np.array([[index[row.tobytes()] for row in batch] for batch in batches])


def last_positions(buffer, n: int) -> np.ndarray:
    """The ``n`` most recent buffer positions, across the ring buffer's wrap."""
    return (buffer.pos - 1 - np.arange(n)) % buffer.buffer_size


@pytest.mark.parametrize(
    ("n_steps", "optimize_memory_usage"),
    [(150, False), (220, False), (220, True)],
    ids=["not_full", "wrapped", "wrapped_optimize_memory_usage"],
)
def test_half_of_each_batch_comes_from_the_last_window_transitions(n_steps, optimize_memory_usage):
    model = filled_model(n_steps, optimize_memory_usage, recent_batch_share=0.5, recent_batch_window=WINDOW)
    buffer = model.replay_buffer
    assert (buffer.recent_batch_share, buffer.recent_batch_window) == (0.5, WINDOW)  # set by the callback
    assert buffer.full is (n_steps > BUFFER_SIZE)
    if buffer.full:
        assert buffer.pos < WINDOW  # the window straddles the wrap: positions 19..0 and 199..170
    valid = buffer.buffer_size - optimize_memory_usage if buffer.full else buffer.pos
    window = last_positions(buffer, WINDOW)
    np.random.seed(1)
    positions = sampled_positions(buffer, 300)
    in_window = np.isin(positions, window)
    # the recent part: 32 of every 64 in the window, whatever the uniform part drew
    assert in_window.sum(axis=1).min() >= round(0.5 * BATCH)
    # in all: 0.5 + 0.5 * 50 / valid (19 200 draws: the binomial std is below 0.004)
    assert in_window.mean() == pytest.approx(0.5 + 0.5 * WINDOW / valid, abs=0.02)
    # the window is drawn uniformly: each of its 50 positions about 1 / 50 of the recent part
    counts = np.bincount(positions[in_window], minlength=BUFFER_SIZE)[window]
    assert counts.min() > 0.6 * counts.mean() and counts.max() < 1.4 * counts.mean()
    if optimize_memory_usage:  # SB3's rule: the slot pos holds the newest next_obs, never a start
        assert buffer.pos not in positions
    # share 0: the window's share of a uniform draw, W / valid
    buffer.set_recent_batches(0.0, WINDOW)
    uniform = sampled_positions(buffer, 300)
    assert np.isin(uniform, window).mean() == pytest.approx(WINDOW / valid, abs=0.02)
    assert set(uniform.ravel()) <= set(range(BUFFER_SIZE)) - ({buffer.pos} if optimize_memory_usage else set())


def sb3_copy(buffer) -> ReplayBuffer:
    """A plain SB3 ``ReplayBuffer`` holding the same transitions as ``buffer``."""
    plain = ReplayBuffer(
        buffer.buffer_size,
        buffer.observation_space,
        buffer.action_space,
        "cpu",
        buffer.n_envs,
        buffer.optimize_memory_usage,
        handle_timeout_termination=not buffer.optimize_memory_usage,
    )
    for name in ("observations", "actions", "rewards", "dones", "timeouts", "pos", "full"):
        setattr(plain, name, getattr(buffer, name))
    if not buffer.optimize_memory_usage:
        plain.next_observations = buffer.next_observations
    return plain


@pytest.mark.parametrize("optimize_memory_usage", [False, True], ids=["plain", "optimize_memory_usage"])
def test_share_zero_draws_sb3s_batches_with_sb3s_random_stream(optimize_memory_usage):
    model = filled_model(220, optimize_memory_usage, recent_batch_window=WINDOW)
    buffer = model.replay_buffer
    assert (buffer.recent_batch_share, buffer.recent_batch_window) == (0.0, WINDOW)
    buffer.rewards[:] = np.random.default_rng(0).normal(size=buffer.rewards.shape)  # a stored r_hat
    buffer.reward_source = None  # SAC's reward is the stored column, as SB3's
    plain = sb3_copy(buffer)
    for seed in (0, 1):
        np.random.seed(seed)
        ours = [buffer.sample(BATCH) for _ in range(5)]
        after_ours = np.random.get_state()[1].copy(), np.random.get_state()[2]
        np.random.seed(seed)
        theirs = [plain.sample(BATCH) for _ in range(5)]
        after_theirs = np.random.get_state()[1], np.random.get_state()[2]
        for a, b in zip(ours, theirs, strict=True):
            for name in a._fields:
                if getattr(b, name) is None:  # SB3's optional fields (discounts)
                    assert getattr(a, name) is None, name
                else:
                    np.testing.assert_array_equal(getattr(a, name).numpy(), getattr(b, name).numpy(), err_msg=name)
        np.testing.assert_array_equal(after_ours[0], after_theirs[0])  # the same draws: the same stream after
        assert after_ours[1] == after_theirs[1]
    # a share changes the batches (the comparison above could fail)
    buffer.set_recent_batches(0.5, WINDOW)
    np.random.seed(0)
    hybrid = buffer.sample(BATCH)
    np.random.seed(0)
    assert not np.array_equal(hybrid.observations.numpy(), plain.sample(BATCH).observations.numpy())


@pytest.mark.parametrize(
    ("share", "window", "message"),
    [
        (1.0, WINDOW, r"recent_batch_share must be in \[0, 1\), got 1.0"),
        (-0.1, WINDOW, r"recent_batch_share must be in \[0, 1\), got -0.1"),
        (0.5, 0, "recent_batch_window must be a positive integer, got 0"),
        (0.5, None, "recent_batch_window must be a positive integer, got None"),
    ],
)
def test_the_buffer_refuses_a_bad_share_or_window(share, window, message):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, buffer_size=BUFFER_SIZE)
    try:
        with pytest.raises(ValueError, match=message):
            model.replay_buffer.set_recent_batches(share, window)
        assert model.replay_buffer.recent_batch_share == 0.0  # nothing was set
    finally:
        model.env.close()


def test_a_short_learn_with_share_half_and_its_save_and_load(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, recent_batch_share=0.5, query_window=200, **tiny_schedule)
    model.learn(400)  # pre-training, the first session at 300, the critic reset, learned-reward steps
    assert model.feedback_sessions == 1 and model.preferences.n_labelled > 0
    buffer = model.replay_buffer
    # the window is the resolved query window: QPA's one buffer of recent trajectories
    assert (model.config.recent_batch_share, model.config.recent_batch_window) == (0.5, None)
    assert (buffer.recent_batch_share, buffer.recent_batch_window) == (0.5, 200)
    np.random.seed(0)
    positions = sampled_positions(buffer, 50)
    assert np.isin(positions, last_positions(buffer, 200)).sum(axis=1).min() >= 32
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = TeamPbrlSAC.load(tmp_path / "model.zip")
    assert (loaded.config.recent_batch_share, loaded.recent_batch_share, loaded.recent_batch_window) == (0.5, 0.5, None)
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    assert (loaded.replay_buffer.recent_batch_share, loaded.replay_buffer.recent_batch_window) == (0.5, 200)


def test_a_buffer_pickled_before_the_setting_loads_with_uniform_batches():
    model = TeamPbrlSAC("MAHalfCheetah", seed=0, buffer_size=BUFFER_SIZE)
    try:
        buffer = model.replay_buffer
        buffer.set_recent_batches(0.5, WINDOW)
        state = buffer.__getstate__()
        del state["recent_batch_share"], state["recent_batch_window"]  # as pickled before
        old = TeamReplayBuffer.__new__(TeamReplayBuffer)
        old.__setstate__(pickle.loads(pickle.dumps(state)))
        assert (old.recent_batch_share, old.recent_batch_window) == (0.0, None)
        assert old.buffer_size == BUFFER_SIZE
    finally:
        model.env.close()


def test_the_qpa_spec_resolves_qpas_query_window_and_share():
    spec = load_spec("highway_qpa_cpu")
    cells = list(spec.cells())
    assert {c.env_id for c in cells} == {"MAHighwayRight-v0"} and len(cells) == 3
    hp = cell_hyperparams(spec, cells[0])
    assert (hp["query_window"], hp["recent_batch_share"]) == (1500, 0.5) and "recent_batch_window" not in hp
    config = PbrlConfig.from_arguments(hp, "highway")
    assert (config.query_window, config.recent_batch_share, config.recent_batch_window) == (1500, 0.5, None)


def test_the_hybrid_replay_spec_keeps_the_default_query_window():
    spec = load_spec("highway_hybrid_replay_cpu")
    hp = cell_hyperparams(spec, next(iter(spec.cells())))
    assert "query_window" not in hp
    config = PbrlConfig.from_arguments(hp, "highway")
    default = PbrlConfig.from_arguments({}, "highway")
    assert (config.recent_batch_share, config.recent_batch_window) == (0.5, 1500)
    assert config.query_window == default.query_window
