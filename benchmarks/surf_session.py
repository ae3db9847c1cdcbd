"""Benchmark: one SURF feedback session's reward-model epochs, autograd passes vs distinct rows (issue 36 item 3).

SURF's reward training at the cpu profile's sizes on MAHalfCheetah-v0 (methods_cheetah_cpu:
50-step labelled centres stored with w = 5 more steps at each end, 10 unlabeled pairs per
query, 4 unlabeled pairs per labelled one in a batch of 128, an ensemble of 3 x 256, tau
0.95). The segments come from a real rollout: ``--transitions`` steps of MAHalfCheetah-v0
(random AI actions, the oracle human) in a :class:`~sb3_teampref.TeamReplayBuffer`, drawn by
its own ``sample_segment_pairs`` from the last 100 episodes as the feedback callback draws
them; the labels are the oracle teacher's (the higher true return of the centre). At 950
labels the buffer holds what it holds at the run's last session (step 96 000).

Before timing, the model is trained (``--warmup-lr``) until it keeps ``--target-share`` of
its pseudo-labels, as a run's late session does (the run's last session kept 88 %), or for
``--warmup-epochs`` epochs: the backward runs only on the rows of kept pseudo-labels, so the
share sets part of the cost. Then
``train_reward_model`` runs one epoch from that same state with ``distinct=False`` (the
autograd passes, SURF's computation before) and ``distinct=True`` (each batch's distinct
rows through each member once, the backward on the rows that reach the loss), alternating
which goes first, ``--rounds`` times, one torch thread. The same seed gives both the same
permutations and crops; their losses are recorded side by side. The cores are shared with
other work, so the ratio of CPU seconds measured side by side is the number to read; the
load average is recorded next to each row.

The breakdown comes from one more epoch of each under ``torch.profiler`` (self CPU time of
each op, grouped), and the rows each distinct-row pass runs (forward and backward) against
the autograd passes' ``2 x 60`` rows per pair.

Usage::

    python benchmarks/surf_session.py                       # 950 labels: benchmarks/results/surf_session.{json,png}
    python benchmarks/surf_session.py --labels 250 500 950  # sessions along the run
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
EPISODE_STEPS = 1000
WINDOW = 100 * EPISODE_STEPS  # the feedback callback's query window: the last 100 episodes


def rollout(n_steps: int, seed: int):
    """A TeamReplayBuffer of ``n_steps`` real MAHalfCheetah-v0 steps, random AI actions."""
    import gymnasium as gym

    import sb3_teampref  # noqa: F401  (registers the team envs)
    from sb3_teampref import TeamReplayBuffer

    env = gym.make("MAHalfCheetah-v0")
    buffer = TeamReplayBuffer(
        n_steps, env.observation_space, env.action_space, device="cpu", action_split=env.get_wrapper_attr("action_split")
    )
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(n_steps):
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        buffer.add(obs[None], next_obs[None], action[None], np.array([reward]), np.array([done]), [info])
        obs = env.reset()[0] if done else next_obs
    return buffer


def session_data(buffer, n_labels: int, transitions: int, seed: int, surf):
    """The labelled and unlabeled pairs of a session at ``n_labels`` labels, the buffer holding
    its first ``transitions`` steps."""
    from sb3_teampref import PreferenceDataset

    full_pos = buffer.pos
    buffer.pos = transitions  # the buffer as it was then
    try:
        rng = np.random.default_rng(seed)
        labelled, unlabeled = (PreferenceDataset(50 + 2 * surf.crop, 17, 6, surf.crop) for _ in range(2))
        queries = buffer.sample_segment_pairs(n_labels, 50, rng, window=WINDOW, margin=surf.crop)
        returns = queries.centre().true_rewards.sum(-1)
        labelled.add(queries, np.where(returns[:, 1] > returns[:, 0], 1.0, 0.0).astype(np.float32), 0)
        unlabeled.add(
            buffer.sample_segment_pairs(n_labels * surf.unlabeled_per_query, 50, rng, window=WINDOW, margin=surf.crop), None, 0
        )
    finally:
        buffer.pos = full_pos
    return labelled, unlabeled


#: Groups of ops for the breakdown (self CPU time); anything else is "other".
OP_GROUPS = {
    "forward matmuls": ("aten::baddbmm", "aten::addmm"),
    "backward matmuls": ("aten::bmm", "aten::addmm_", "aten::mm"),
    "activations and their gradients": (
        "aten::leaky_relu",
        "aten::leaky_relu_",
        "aten::tanh",
        "aten::tanh_",
        "aten::leaky_relu_backward",
        "aten::tanh_backward",
        "aten::where",
        "aten::gt",
        "aten::rsub",
    ),
    "gathers, concatenation, unique": (
        "aten::index",
        "aten::index_select",
        "aten::cat",
        "aten::_unique2",
        "aten::index_add_",
        "aten::copy_",
        "aten::nonzero",
        "aten::clamp",
    ),
    "optimiser (Adam)": ("aten::_foreach_", "aten::lerp_", "aten::addcmul_", "aten::addcdiv_", "aten::sqrt", "aten::_fused_adam"),
    "crops, losses, sums": ("aten::mul", "aten::sum", "aten::_log_softmax", "aten::randint", "aten::rand", "aten::randperm"),
}


def group_of(name: str) -> str:
    """The breakdown group of an op's name."""
    for group, names in OP_GROUPS.items():
        if any(name == n or (n.endswith("_") and n.startswith("aten::_foreach") and name.startswith(n)) for n in names):
            return group
    return "other"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--labels", type=int, nargs="+", default=[950], help="labels of each session benchmarked")
    parser.add_argument("--transitions", type=int, default=96_000, help="steps rolled out (the buffer at the last session)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--warmup-epochs", type=int, default=12, help="at most this many epochs before timing ...")
    parser.add_argument("--target-share", type=float, default=0.85, help="... stopping once this share of pseudo-labels is kept")
    parser.add_argument("--warmup-lr", type=float, default=1e-3, help="the warm-up's Adam learning rate (timed epochs: 3e-4)")
    parser.add_argument("--no-profile", action="store_true", help="skip the profiled epochs")
    parser.add_argument("--name", default="surf_session", help="file stem under benchmarks/results")
    args = parser.parse_args()

    import matplotlib
    import torch as th
    from torch.profiler import ProfilerActivity, profile

    from sb3_teampref.rewards import member_pass
    from sb3_teampref.rewards.reward_model import RewardEnsemble
    from sb3_teampref.rewards.surf import SurfConfig
    from sb3_teampref.rewards.trainer import train_reward_model

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    th.set_num_threads(1)
    surf = SurfConfig()
    clock = time.process_time()
    buffer = rollout(args.transitions, seed=0)
    print(f"rollout of {args.transitions} steps: {time.process_time() - clock:.1f} CPU s", flush=True)

    # rows counted in MemberPass: forward rows and backward rows per epoch
    counts = defaultdict(int)
    forward, backward = member_pass.MemberPass.forward, member_pass.MemberPass.backward

    def counted_forward(self, member, x):
        counts["forward"] += x.shape[0]
        return forward(self, member, x)

    def counted_backward(self, member, rows, grad):
        counts["backward"] += grad.shape[0]
        return backward(self, member, rows, grad)

    member_pass.MemberPass.forward, member_pass.MemberPass.backward = counted_forward, counted_backward

    rows = []
    for n_labels in args.labels:
        # sessions every 5 000 steps from step 6 000, 50 labels each: the buffer at this session
        transitions = min(args.transitions, 1000 + 5000 * (n_labels // 50))
        labelled, unlabeled = session_data(buffer, n_labels, transitions, seed=n_labels, surf=surf)
        th.manual_seed(0)
        model = RewardEnsemble(17, 6)
        model.optimizer.param_groups[0]["lr"] = args.warmup_lr
        warm = []
        while len(warm) < args.warmup_epochs and (not warm or warm[-1]["pseudo_label_share"] < args.target_share):
            warm.append(train_reward_model(model, labelled, 1, 2.0, surf, unlabeled))
            print(n_labels, "warm-up", json.dumps(warm[-1]), flush=True)
        model.optimizer.param_groups[0]["lr"] = model.learning_rate

        def epoch(distinct: bool, seed: int, model=model, labelled=labelled, unlabeled=unlabeled):
            m = copy.deepcopy(model)
            th.manual_seed(seed)
            counts.clear()
            wall, cpu = time.perf_counter(), time.process_time()
            stats = train_reward_model(m, labelled, 1, 2.0, surf, unlabeled, distinct=distinct)
            return {
                "wall": time.perf_counter() - wall,
                "cpu": time.process_time() - cpu,
                "loss": stats["loss"],
                "accuracy": stats["accuracy"],
                "pseudo_label_share": stats["pseudo_label_share"],
                "forward_rows": counts["forward"],
                "backward_rows": counts["backward"],
            }

        runs = {"autograd": [], "distinct": []}
        for r in range(args.rounds):
            for path in ("autograd", "distinct") if r % 2 == 0 else ("distinct", "autograd"):
                runs[path].append(epoch(path == "distinct", seed=100 + r))
                runs[path][-1]["load_average"] = os.getloadavg()[0]
                print(n_labels, path, json.dumps(runs[path][-1]), flush=True)
        row = {
            "labels": n_labels,
            "transitions": transitions,
            "warmup": warm,
            "runs": runs,
            "loss_rel_diff": max(
                abs(a["loss"] - b["loss"]) / abs(a["loss"]) for a, b in zip(runs["autograd"], runs["distinct"], strict=True)
            ),
        }
        for key in ("cpu", "wall"):
            ratios = [a[key] / b[key] for a, b in zip(runs["autograd"], runs["distinct"], strict=True)]
            row[f"speedup_{key}"] = float(np.median(ratios))
            for path in runs:
                row[f"{path}_{key}_seconds_per_epoch"] = float(np.median([run[key] for run in runs[path]]))
        pairs_rows = 3 * (n_labels + surf.mu * n_labels) * 2 * (50 + 2 * surf.crop)  # members x pairs x 2 x 60
        row["autograd_rows"] = pairs_rows
        row["distinct_forward_share"] = runs["distinct"][0]["forward_rows"] / pairs_rows
        row["distinct_backward_share"] = runs["distinct"][0]["backward_rows"] / pairs_rows
        if not args.no_profile:
            row["breakdown"] = {}
            for path in ("autograd", "distinct"):
                m = copy.deepcopy(model)
                th.manual_seed(100)
                with profile(activities=[ProfilerActivity.CPU]) as prof:
                    train_reward_model(m, labelled, 1, 2.0, surf, unlabeled, distinct=path == "distinct")
                groups = defaultdict(float)
                for event in prof.key_averages():
                    groups[group_of(event.key)] += event.self_cpu_time_total / 1e6
                total = sum(groups.values())
                row["breakdown"][path] = {g: {"seconds": s, "share": s / total} for g, s in sorted(groups.items())}
                print(n_labels, path, "breakdown", json.dumps({g: round(s / total, 3) for g, s in groups.items()}), flush=True)
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k not in ("runs", "breakdown")}), flush=True)

    RESULTS.mkdir(exist_ok=True)
    result = {"torch_threads": 1, "rounds": args.rounds, "target_share": args.target_share, "rows": rows}
    (RESULTS / f"{args.name}.json").write_text(json.dumps(result, indent=2) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.arange(len(rows))
    for offset, path in ((-0.2, "autograd"), (0.2, "distinct")):
        axes[0].bar(x + offset, [r[f"{path}_cpu_seconds_per_epoch"] for r in rows], width=0.4, label=path)
    axes[0].set_xticks(x, [f"{r['labels']} labels" for r in rows])
    axes[0].set_ylabel("CPU seconds per SURF epoch (1 thread)")
    axes[0].set_title("SURF reward-model epoch, MAHalfCheetah-v0 segments")
    axes[0].legend()
    if rows and "breakdown" in rows[-1]:
        last = rows[-1]["breakdown"]
        groups = sorted({g for b in last.values() for g in b})
        bottom = np.zeros(2)
        for g in groups:
            seconds = np.array([last[p].get(g, {"seconds": 0.0})["seconds"] for p in ("autograd", "distinct")])
            axes[1].bar([0, 1], seconds, bottom=bottom, label=g)
            bottom += seconds
        axes[1].set_xticks([0, 1], ["autograd", "distinct"])
        axes[1].set_ylabel("profiled self CPU seconds")
        axes[1].set_title(f"Where an epoch goes, {rows[-1]['labels']} labels")
        axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / f"{args.name}.png", dpi=120)


if __name__ == "__main__":
    main()
