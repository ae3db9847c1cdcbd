"""Benchmark: relabeling, a reward-model epoch and per-step rewards, before and after (issue 14, item 5).

At MAHalfCheetah's sizes (observation 17, joint action 6 of which the AI's 3; PEBBLE's
ensemble of 3 members of 3 x 256), old and new side by side in one process, interleaved over
``--rounds`` rounds, so that both see the same background load (the load average is recorded
next to each number):

* **relabel**: :meth:`TeamReplayBuffer.relabel` of a full buffer of ``--transitions`` with
  ``predict_mean_std``, with each of ``--threads`` torch threads. The baseline is a faithful copy of the
  previous code (marked ``BASELINE`` below: gathered positions in chunks of 16 384, the
  model's autograd-module forward in chunks of 65 536 under ``no_grad``, mean and std in
  numpy). The matmul bound is the same GEMMs timed alone.
* **epoch**: one epoch of :func:`~sb3_teampref.rewards.trainer.train_reward_model` at
  ``--labels`` labelled pairs (PEBBLE: 50-step segments; SURF: 60-step stored segments, 4
  unlabeled pairs per labelled one), one thread. The baseline is ``micro_batch`` at least the
  batch size: one forward / backward pass per batch, which gives bit-identical weights to the
  previous trainer (checked by hand against ``git show eae93d0:sb3_teampref/rewards/trainer.py``).
  The same seed gives both the same permutations and crops; the loss of each is recorded.
* **per step**: the learned reward (and std) of one new transition, as
  :meth:`TeamReplayBuffer.add` asks for it: ``predict_mean_std`` through torch
  (``numpy_max_rows = 0``) against its numpy forward for small batches (the default).

Usage::

    python benchmarks/reward_speed.py   # writes benchmarks/results/reward_speed.{json,png}
    python benchmarks/reward_speed.py --skip epoch step --threads 2 --name reward_speed_relabel   # the relabel alone
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
OBS_DIM, AI_DIM, HUMAN_DIM = 17, 3, 3


def timed(fn) -> tuple[float, float]:
    """Wall and process (CPU) seconds of ``fn()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--transitions", type=int, default=1_000_000)
    parser.add_argument("--threads", type=int, nargs="+", default=[2, 1], help="torch threads for the relabel, one run each")
    parser.add_argument("--labels", type=int, default=950)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--methods", nargs="+", default=["pebble", "surf"], choices=["pebble", "surf"])
    parser.add_argument("--skip", nargs="*", default=[], choices=["relabel", "epoch", "step"])
    parser.add_argument(
        "--name", default="reward_speed", help="file stem under benchmarks/results (a partial run: keep the full one)"
    )
    args = parser.parse_args()

    import matplotlib
    import torch as th
    from gymnasium import spaces

    from sb3_teampref import ActionSplit, PreferenceDataset, TeamReplayBuffer
    from sb3_teampref.data.preferences import SegmentPairs
    from sb3_teampref.rewards.reward_model import RewardEnsemble
    from sb3_teampref.rewards.surf import SurfConfig
    from sb3_teampref.rewards.trainer import train_reward_model

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    rng = np.random.default_rng(0)
    result: dict = {"cpu_count": os.cpu_count(), "torch": th.__version__, "args": vars(args)}

    # ------------------------------------------------------------------ relabel
    def baseline_members(model: RewardEnsemble, obs: np.ndarray, joint: np.ndarray, chunk: int = 65_536) -> np.ndarray:
        """BASELINE: the previous ``RewardEnsemble._members_np``."""
        model.check_inputs(obs, joint)
        x = np.concatenate([np.asarray(obs, dtype=np.float32), np.asarray(joint, dtype=np.float32)], axis=-1)
        lead = x.shape[:-1]
        x = x.reshape(-1, x.shape[-1])
        out = np.empty((model.ensemble_size, x.shape[0]), dtype=np.float32)
        with th.no_grad():
            for i in range(0, x.shape[0], chunk):
                xb = th.as_tensor(x[i : i + chunk], device=model.device)
                out[:, i : i + chunk] = model(xb.expand(model.ensemble_size, -1, -1)).cpu().numpy()
        return out.reshape(model.ensemble_size, *lead)

    def baseline_relabel(buffer: TeamReplayBuffer, model: RewardEnsemble, batch_size: int = 16_384) -> None:
        """BASELINE: the previous ``TeamReplayBuffer.relabel`` with ``predict_mean_std``."""
        positions = np.arange(buffer.n_stored)
        for start in range(0, len(positions), batch_size):
            p = positions[start : start + batch_size]
            members = baseline_members(model, buffer.observations[p], buffer.joint_actions(p))
            buffer.rewards[p] = members.mean(axis=0).reshape(len(p), buffer.n_envs)
            buffer.reward_stds[p] = members.std(axis=0).reshape(len(p), buffer.n_envs)

    model = RewardEnsemble(OBS_DIM, AI_DIM + HUMAN_DIM)
    if "relabel" not in args.skip:
        split = ActionSplit.build(list(range(AI_DIM, AI_DIM + HUMAN_DIM)), list(range(AI_DIM)), AI_DIM + HUMAN_DIM)
        buffer = TeamReplayBuffer(
            args.transitions,
            spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32),
            spaces.Box(-1, 1, (AI_DIM,), np.float32),
            device="cpu",
            action_split=split,
        )
        buffer.observations[:] = rng.normal(size=buffer.observations.shape)
        buffer.actions[:] = rng.uniform(-1, 1, size=buffer.actions.shape)
        buffer.human_actions[:] = rng.uniform(-1, 1, size=buffer.human_actions.shape)
        buffer.full = True
        # the same GEMMs alone (8 192 rows at a time, as the new path): the matmul bound
        dims = [OBS_DIM + AI_DIM + HUMAN_DIM, 256, 256, 256, 1]
        chunk, members = 8192, model.ensemble_size
        gemm_in = [th.randn(members, chunk, d) for d in dims[:-1]]
        gemm_w = [th.randn(members, a, b) for a, b in itertools.pairwise(dims)]
        flop = 2.0 * args.transitions * members * sum(a * b for a, b in itertools.pairwise(dims))

        def gemms_alone() -> None:
            for _ in range(-(-args.transitions // chunk)):
                for x, w in zip(gemm_in, gemm_w, strict=True):
                    th.bmm(x, w)

        result["relabel"] = {"transitions": args.transitions, "gflop": flop / 1e9, "by_threads": {}}
        for threads in args.threads:
            th.set_num_threads(threads)
            rows = {"baseline": [], "new": [], "matmul_alone": []}
            for _ in range(args.rounds):
                for name, fn in (
                    ("baseline", lambda: baseline_relabel(buffer, model)),
                    ("new", lambda: buffer.relabel(model.predict_mean_std)),
                    ("matmul_alone", gemms_alone),
                ):
                    load = os.getloadavg()[0]
                    wall, cpu = timed(fn)
                    rows[name].append({"wall_s": wall, "cpu_s": cpu, "load_average_1min": load})
                    print(
                        json.dumps(
                            {"relabel": name, "threads": threads, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "load": load}
                        ),
                        flush=True,
                    )
            result["relabel"]["by_threads"][str(threads)] = {
                "rounds": rows,
                "best_wall_s": {k: min(r["wall_s"] for r in v) for k, v in rows.items()},
                "best_cpu_s": {k: min(r["cpu_s"] for r in v) for k, v in rows.items()},
            }
        new_rewards, new_stds = buffer.rewards.copy(), buffer.reward_stds.copy()
        baseline_relabel(buffer, model)
        result["relabel"]["max_abs_diff_reward"] = float(np.abs(new_rewards - buffer.rewards).max())
        result["relabel"]["max_abs_diff_std"] = float(np.abs(new_stds - buffer.reward_stds).max())
        del buffer

    # ------------------------------------------------------------------ epoch
    th.set_num_threads(1)

    def dataset(k: int, length: int, margin: int) -> PreferenceDataset:
        obs = rng.normal(size=(k, 2, length, OBS_DIM)).astype(np.float32)
        acts = rng.uniform(-1, 1, size=(k, 2, length, AI_DIM + HUMAN_DIM)).astype(np.float32)
        rewards = (np.concatenate([obs, acts], -1) @ rng.normal(size=OBS_DIM + AI_DIM + HUMAN_DIM)).astype(np.float32)
        data = PreferenceDataset(length, OBS_DIM, AI_DIM + HUMAN_DIM, margin)
        labels = (rewards[:, 1].sum(-1) > rewards[:, 0].sum(-1)).astype(np.float32)
        data.add(SegmentPairs(obs, acts, rewards, np.zeros((k, 2, 2), dtype=np.int64), margin), labels, session=0)
        return data

    if "epoch" not in args.skip:
        result["epoch"] = {}
        for method in args.methods:
            surf = SurfConfig() if method == "surf" else None
            margin = surf.crop if surf else 0
            labelled = dataset(args.labels, 50 + 2 * margin, margin)
            unlabeled = dataset(args.labels * surf.unlabeled_per_query, 50 + 2 * margin, margin) if surf else None
            rows = {"baseline": [], "new": []}
            for _ in range(args.rounds):
                for name, micro in (("baseline", 10**9), ("new", None)):
                    th.manual_seed(0)
                    reward_model = RewardEnsemble(OBS_DIM, AI_DIM + HUMAN_DIM)
                    kwargs = {} if micro is None else {"micro_batch": micro}
                    stats: dict = {}
                    load = os.getloadavg()[0]
                    wall, cpu = timed(
                        lambda m=reward_model, kw=kwargs, st=stats, data=labelled, s=surf, u=unlabeled: st.update(
                            train_reward_model(m, data, 1, 2.0, s, u, **kw)
                        )
                    )
                    row = {"wall_s": wall, "cpu_s": cpu, "load_average_1min": load, "loss": stats["loss"]}
                    rows[name].append(row)
                    print(json.dumps({"epoch": method, "labels": args.labels, "run": name, **row}), flush=True)
            result["epoch"][method] = {
                "labels": args.labels,
                "rounds": rows,
                "best_wall_s": {k: min(r["wall_s"] for r in v) for k, v in rows.items()},
                "best_cpu_s": {k: min(r["cpu_s"] for r in v) for k, v in rows.items()},
            }

    # ------------------------------------------------------------------ per step
    if "step" not in args.skip:
        torch_model = RewardEnsemble(OBS_DIM, AI_DIM + HUMAN_DIM)
        torch_model.load_state_dict(model.state_dict())
        torch_model.numpy_max_rows = 0  # the torch path for every batch size
        obs = rng.normal(size=(1, OBS_DIM)).astype(np.float32)
        joint = rng.uniform(-1, 1, size=(1, AI_DIM + HUMAN_DIM)).astype(np.float32)
        np.testing.assert_allclose(
            model.predict_mean_std(obs, joint), torch_model.predict_mean_std(obs, joint), rtol=1e-5, atol=1e-6
        )
        calls, rows = 2000, {"torch": [], "numpy": []}
        for _ in range(args.rounds):
            for name, fn in (("torch", torch_model.predict_mean_std), ("numpy", model.predict_mean_std)):
                wall, _ = timed(lambda f=fn: [f(obs, joint) for _ in range(calls)])
                rows[name].append(wall / calls * 1e6)
        result["step"] = {"us_per_call": rows, "best_us": {k: min(v) for k, v in rows.items()}}
        print(json.dumps(result["step"]["best_us"]), flush=True)

    result["load_average_end"] = os.getloadavg()
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(result, indent=2) + "\n")

    panels = [k for k in ("relabel", "epoch", "step") if k in result]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 3.6), squeeze=False)
    for ax, key in zip(axes[0], panels, strict=True):
        if key == "relabel":
            by = result["relabel"]["by_threads"]
            names = [f"{name}\n{t} thr" for t in by for name in ("baseline", "new", "matmul_alone")]
            values = [by[t]["best_wall_s"][name] for t in by for name in ("baseline", "new", "matmul_alone")]
            ax.bar(names, values, color=["tab:gray", "tab:blue", "tab:green"] * len(by))
            ax.axhline(6.0, color="k", ls="--", lw=1, label="target 6 s (2 cores)")
            ax.set_title(f"relabel {args.transitions:,} transitions")
            ax.set_ylabel("best wall s")
            ax.tick_params(axis="x", labelsize=7)
            ax.legend()
        elif key == "epoch":
            names = [f"{m}\n{n}" for m in result["epoch"] for n in ("baseline", "new")]
            values = [result["epoch"][m]["best_cpu_s"][n] for m in result["epoch"] for n in ("baseline", "new")]
            ax.bar(names, values, color=["tab:gray", "tab:blue"] * len(result["epoch"]))
            ax.set_title(f"reward epoch at {args.labels} labels, 1 thread")
            ax.set_ylabel("best CPU s")
        else:
            best = result["step"]["best_us"]
            ax.bar(["torch", "numpy"], list(best.values()), color=["tab:gray", "tab:blue"])
            ax.set_title("learned reward of one new transition")
            ax.set_ylabel("best us per call")
    fig.suptitle(f"load average at the end {result['load_average_end'][0]:.1f} on {os.cpu_count()} cores", fontsize=9)
    fig.tight_layout()
    fig.savefig(RESULTS / f"{args.name}.png", dpi=120)
    print(f"wrote {RESULTS / args.name}.json and .png")


if __name__ == "__main__":
    main()
