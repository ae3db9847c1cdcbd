"""Benchmark: does a learned reward rank the true team reward's levels?

Reads a ``TeamReplayBuffer`` saved by ``model.save_replay_buffer`` (a grid cell's or a
checkpoint's of the retired ``pbrl_vs_sac.py``: ``replay_buffer.pkl``). The buffer holds, per transition, the
learned reward SAC trains on (``rewards``, relabeled by the last feedback session) and the true
team reward (``true_rewards``, kept for the scripted teacher and diagnostics only). This script
groups the transitions by true reward, by its levels where it has at most 20 (MA Highway's
Table 5), else by deciles, and gives per group the count and the learned reward's mean and
std, and over all transitions the Pearson and Spearman correlations.

Usage::

    python benchmarks/learned_reward_profile.py runs/benchmark_checkpoints/MAHighwayRight-v0/<human>/pbrl_seed0/replay_buffer.pkl

Writes ``benchmarks/results/learned_reward_profile.json`` and ``.png`` (``--out`` to change).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
#: At most this many distinct true rewards are grouped level by level, more by deciles.
MAX_LEVELS = 20


def reward_profile(learned: np.ndarray, true: np.ndarray) -> dict:
    """Per group of true reward, the learned reward's count, mean and std; the correlations."""
    from scipy.stats import pearsonr, spearmanr

    levels = np.unique(true)
    if len(levels) <= MAX_LEVELS:
        groups = [(f"{v:g}", true == v) for v in levels]
    else:
        edges = np.quantile(true, np.linspace(0, 1, 11))
        bins = np.clip(np.searchsorted(edges, true, side="right") - 1, 0, 9)
        groups = [(f"[{edges[i]:.3g}, {edges[i + 1]:.3g}]", bins == i) for i in range(10)]
    return {
        "transitions": len(true),
        "pearson": float(pearsonr(learned, true)[0]),
        "spearman": float(spearmanr(learned, true)[0]),
        "by_true_reward": [
            {
                "true_reward": name,
                "count": int(m.sum()),
                "learned_mean": float(learned[m].mean()),
                "learned_std": float(learned[m].std()),
            }
            for name, m in groups
            if m.any()
        ],
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("buffer", help="a TeamReplayBuffer pickle (model.save_replay_buffer)")
    parser.add_argument("--out", default=str(RESULTS / "learned_reward_profile"))
    args = parser.parse_args(argv)
    if not Path(args.buffer).is_file():
        parser.error(f"no replay buffer pickle at {args.buffer!r}")

    from stable_baselines3.common.save_util import load_from_pkl

    buffer = load_from_pkl(args.buffer)
    if not hasattr(buffer, "true_rewards"):
        parser.error(f"{args.buffer!r} holds a {type(buffer).__name__}, not a TeamReplayBuffer (no true rewards)")
    n = buffer.buffer_size if buffer.full else buffer.pos
    record = {"buffer": args.buffer, **reward_profile(buffer.rewards[:n].ravel(), buffer.true_rewards[:n].ravel())}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = record["by_true_reward"]
    fig, ax = plt.subplots(figsize=(7, 3.4))
    ax.bar(range(len(rows)), [r["learned_mean"] for r in rows], yerr=[r["learned_std"] for r in rows], color="tab:blue")
    ax.set_xticks(range(len(rows)), [f"{r['true_reward']}\n(n={r['count']})" for r in rows], fontsize=7)
    ax.set_xlabel("true team reward")
    ax.set_ylabel("learned reward, mean ± std")
    ax.set_title(
        f"{Path(args.buffer).parent.name}: Pearson {record['pearson']:.2f}, Spearman {record['spearman']:.2f}", fontsize=9
    )
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


if __name__ == "__main__":
    main()
