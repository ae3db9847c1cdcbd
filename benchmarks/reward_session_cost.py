"""Benchmark: cost of one reward-model epoch, PEBBLE vs SURF, on a CPU.

One epoch of ``RewardEnsemble.train_on`` over ``n`` labelled pairs of MA MuJoCo-sized segments
(obs 17, joint action 6, the MAHalfCheetah shapes): PEBBLE with 50-step segments, SURF with
60-step stored segments (50 + 2w), mu = 4 unlabeled pairs per labelled one out of 10 per label.
Data are synthetic (Gaussian observations, labels from a fixed linear reward), so the
accuracies only say how far three epochs get; the timing is what counts. Both methods run in
the same process one after the other, so their ratio is measured under the same load.

Usage::

    python benchmarks/reward_session_cost.py --labels 250 950 --epochs 3
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--labels", type=int, nargs="+", default=[250, 950])
    parser.add_argument("--epochs", type=int, default=3)
    args = parser.parse_args()

    import matplotlib
    import torch as th

    from sb3_teampref.data.preferences import PreferenceDataset, SegmentPairs
    from sb3_teampref.rewards.reward_model import RewardEnsemble
    from sb3_teampref.rewards.surf import SurfConfig

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    th.set_num_threads(1)
    rng = np.random.default_rng(0)
    obs_dim, act_dim = 17, 6
    weights = rng.normal(size=obs_dim + act_dim)

    def pairs(k: int, length: int, margin: int) -> SegmentPairs:
        obs = rng.normal(size=(k, 2, length, obs_dim)).astype(np.float32)
        acts = rng.uniform(-1, 1, size=(k, 2, length, act_dim)).astype(np.float32)
        rewards = (np.concatenate([obs, acts], -1) @ weights).astype(np.float32)
        return SegmentPairs(obs, acts, rewards, np.zeros((k, 2, 2), dtype=np.int64), margin)

    rows = []
    for n in args.labels:
        row = {"labels": n}
        for method, surf in (("pebble", None), ("surf", SurfConfig())):
            margin = surf.crop if surf else 0
            length = 50 + 2 * margin
            labelled = PreferenceDataset(length, obs_dim, act_dim, margin)
            queries = pairs(n, length, margin)
            returns = queries.true_rewards.sum(-1)
            labelled.add(queries, (returns[:, 1] > returns[:, 0]).astype(np.float32), 0)
            unlabeled = None
            if surf is not None:
                unlabeled = PreferenceDataset(length, obs_dim, act_dim, margin)
                unlabeled.add(pairs(surf.unlabeled_per_query * n, length, margin), None, 0)
            model = RewardEnsemble(obs_dim, act_dim)
            t0 = time.perf_counter()
            stats = model.train_on(labelled, max_epochs=args.epochs, early_stop_accuracy=2.0, surf=surf, unlabeled=unlabeled)
            row[f"{method}_seconds_per_epoch"] = (time.perf_counter() - t0) / args.epochs
            row[f"{method}_accuracy"] = stats["accuracy"]
        row["surf_over_pebble"] = row["surf_seconds_per_epoch"] / row["pebble_seconds_per_epoch"]
        rows.append(row)
        print(json.dumps(row), flush=True)

    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "reward_session_cost.json").write_text(json.dumps({"epochs": args.epochs, "rows": rows}, indent=2) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = np.arange(len(rows))
    for offset, method in ((-0.2, "pebble"), (0.2, "surf")):
        ax.bar(x + offset, [r[f"{method}_seconds_per_epoch"] for r in rows], width=0.4, label=method.upper())
    ax.set_xticks(x, [f"{r['labels']} labels" for r in rows])
    ax.set_ylabel("seconds per reward-model epoch (1 thread)")
    ax.set_title("Reward-model epoch cost, MA MuJoCo shapes")
    ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / "reward_session_cost.png", dpi=120)


if __name__ == "__main__":
    main()
