"""Benchmark: TeamPbrlSAC (PEBBLE, preferences only) vs SB3 SAC on the true team reward.

Both train the AI agent of one team env (default MAHalfCheetah-v0) with the same default
human (Specified Orchestration). Each seed runs the two algorithms side by side, one process
each with one torch thread, so their steps-per-second ratio is measured under the same
machine load. Evaluation (true team return and, where the env reports ``is_success``, the
success rate; default human, deterministic AI) happens every ``--eval-freq`` steps and is
excluded from the timing.

Usage::

    python benchmarks/pbrl_vs_sac.py --steps 100000 --seeds 0 1 2
    python benchmarks/pbrl_vs_sac.py --env MAHighwayRight-v0 --steps 30000 --eval-freq 2000 --eval-episodes 10
    python benchmarks/pbrl_vs_sac.py --algos pbrl surf rune --seeds 0 1   # PEBBLE vs SURF vs RUNE
    python benchmarks/pbrl_vs_sac.py --report-only   # re-aggregate existing runs

``--algos`` picks what runs side by side per seed: ``pbrl`` (TeamPbrlSAC, PEBBLE), ``surf``,
``rune`` (TeamPbrlSAC with that method, same schedule and label budget) and ``sac`` (true
reward). Writes ``benchmarks/results/pbrl_vs_sac_<env>.json`` and ``.png`` when ``sac`` is
among them, else ``methods_<env>``; per-run results live in ``benchmarks/results/runs/<env>/``
and a finished run of the same ``--steps`` and the same default human is not repeated
(PEBBLE's runs are shared by both tables); the runs still to do start ``--jobs`` at a time
(default: one seed's algorithms side by side). An unfinished run checkpoints after every
evaluation in ``runs/benchmark_checkpoints/<env>/<human>/`` and resumes from there when the
same command runs again (SURF's 100k-step runs take longer than a session here).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
RUNS = RESULTS / "runs"
#: Resumable state of unfinished runs (model, replay buffer, curve); not committed.
CHECKPOINTS = Path(__file__).parents[1] / "runs" / "benchmark_checkpoints"

# Per domain family. MuJoCo: 1 000 labels over 100k steps: first session after 1k seed + 5k
# pre-training steps, then every 5 000 steps with 50 queries (19 sessions, 950 labels).
# Highway: the paper's Table 6 schedule (TeamPbrlSAC's defaults): every 500 steps, 25
# queries, 800 labels, 1 000 pre-training steps.
PBRL_KWARGS = {
    "mujoco": dict(feedback_freq=5000, queries_per_session=50, max_labels=1000, unsupervised_steps=5000, learning_starts=1000),
    "highway": dict(learning_starts=1000),
}


#: benchmark algo name -> TeamPbrlSAC method ("pbrl" is PEBBLE, the name of the first runs)
METHOD = {"pbrl": "pebble", "surf": "surf", "rune": "rune"}
#: Issue 13's bar for MA Highway: the success rate SAC on the true reward must reach.
SUCCESS_THRESHOLD = 0.6
LABELS = {
    "pbrl": ("TeamPbrlSAC, PEBBLE (preferences)", "tab:blue"),
    "surf": ("TeamPbrlSAC, SURF (preferences)", "tab:green"),
    "rune": ("TeamPbrlSAC, RUNE (preferences)", "tab:red"),
    "sac": ("SAC (true reward)", "tab:orange"),
}


def pbrl_kwargs(env_id: str) -> dict:
    from sb3_teampref import DOMAINS

    return PBRL_KWARGS[DOMAINS[env_id].family]


def default_human(env_id: str) -> str:
    """The default human's name (the domain's first oracle): part of a run's identity."""
    from sb3_teampref import DOMAINS

    return DOMAINS[env_id].oracles[0]


def finished_runs(env_id: str, steps: int) -> dict[tuple[str, int], dict]:
    """The finished runs of ``env_id`` made with ``steps`` steps and today's default human.

    A run of another length, or one made before the domain's default human changed (MA
    Highway's IDM driver before its centralised SAC expert), is stale: it is neither reused nor
    reported, and the same command runs it again.
    """
    runs = (json.loads(p.read_text()) for p in (RUNS / env_id).glob("*.json"))
    human = default_human(env_id)
    return {(r["algo"], r["seed"]): r for r in runs if r.get("human") == human and r["steps"] == steps}


def run_one(env_id: str, algo: str, seed: int, steps: int, eval_freq: int, eval_episodes: int, checkpoint: Path) -> dict:
    """Train one algorithm for one seed; return its learning curve and timing.

    After every evaluation the model, its replay buffer and the curve so far are saved in
    ``checkpoint``; a run started again with the same arguments resumes from there (SB3's
    ``load`` + ``learn(..., reset_num_timesteps=False)``), so a long run can span sessions.
    A resumed run is not bit-identical to an uninterrupted one: the random streams restart.
    """
    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy

    import sb3_teampref  # noqa: F401  (registers the envs)
    from sb3_teampref import TeamPbrlSAC
    from sb3_teampref.experiments.cell import restore_checkpoint, save_checkpoint

    th.set_num_threads(1)

    class Curve(BaseCallback):
        def __init__(self, state: dict | None):
            super().__init__()
            self.steps, self.returns, self.stds, self.successes, self.eval_seconds = [], [], [], [], 0.0
            self.train_seconds_before = 0.0  # of earlier sessions, when resumed
            if state is not None:
                self.steps, self.returns, self.stds, self.successes = (
                    state[k] for k in ("steps", "returns", "stds", "successes")
                )
                self.train_seconds_before = state["train_seconds"]
            self.eval_env = gym.make(env_id)  # full access to the default human
            self.start = time.perf_counter()

        def _checkpoint(self, train_seconds: float) -> None:
            # A run killed mid-write (a session ending) keeps its previous checkpoint intact.
            curve = dict(steps=self.steps, returns=self.returns, stds=self.stds, successes=self.successes)
            save_checkpoint(self.model, checkpoint, {**curve, "train_seconds": train_seconds})

        def _evaluate(self):
            t0 = time.perf_counter()
            ends = []

            def record_success(local_vars, _globals):
                if local_vars["done"] and "is_success" in local_vars["info"]:
                    ends.append(bool(local_vars["info"]["is_success"]))

            mean, std = evaluate_policy(
                self.model, self.eval_env, n_eval_episodes=eval_episodes, deterministic=True, warn=False, callback=record_success
            )
            self.steps.append(int(self.num_timesteps))
            self.returns.append(float(mean))
            self.stds.append(float(std))
            self.successes.append(float(np.mean(ends)) if ends else None)
            print(f"[{algo} seed {seed}] step {self.num_timesteps}: return {mean:.1f} +/- {std:.1f}", flush=True)
            self._checkpoint(train_seconds=self.train_seconds_before + t0 - self.start - self.eval_seconds)
            self.eval_seconds += time.perf_counter() - t0  # evaluation and checkpoint are not timed

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_freq == 0:
                self._evaluate()
            return True

    kwargs = pbrl_kwargs(env_id)
    state = restore_checkpoint(checkpoint)
    if state is not None:
        cls = SAC if algo == "sac" else TeamPbrlSAC
        model = cls.load(checkpoint / "model.zip", env=gym.make(env_id) if algo == "sac" else None)
        model.load_replay_buffer(checkpoint / "replay_buffer.pkl")
        print(f"[{algo} seed {seed}] resumed at step {model.num_timesteps} from {checkpoint}", flush=True)
    elif algo == "sac":
        model = SAC("MlpPolicy", gym.make(env_id), seed=seed, learning_starts=kwargs["learning_starts"])
    else:
        model = TeamPbrlSAC(env_id, seed=seed, method=METHOD[algo], **kwargs)
    curve = Curve(state)
    model.learn(steps - model.num_timesteps, callback=curve, reset_num_timesteps=state is None)
    train_seconds = curve.train_seconds_before + time.perf_counter() - curve.start - curve.eval_seconds
    result = {
        "env": env_id,
        "algo": algo,
        "seed": seed,
        "steps": steps,
        "human": default_human(env_id),
        "eval_steps": curve.steps,
        "eval_returns": curve.returns,
        "eval_stds": curve.stds,
        "eval_success_rates": curve.successes,
        "train_seconds": train_seconds,
        "steps_per_second": steps / train_seconds,
        "torch_threads": 1,
    }
    if algo != "sac":
        result["labels"] = model.preferences.n_labelled
        result["last_session"] = model.last_session_stats
        result["feedback_seconds"] = model.feedback_seconds  # queries + reward training + relabeling
    return result


def aggregate(env_id: str, steps: int, seeds: list[int], algos: list[str]) -> dict:
    """Merge per-run results into one table, JSON and PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sb3_teampref import DOMAINS

    runs = finished_runs(env_id, steps)
    table: dict = {"env": env_id, "steps": steps, "seeds": seeds, "pbrl_kwargs": pbrl_kwargs(env_id), "per_seed": [], "algos": {}}
    with_success = any("eval_success_rates" in r for r in runs.values())
    fig, axes = plt.subplots(1, 2 if with_success else 1, figsize=(12 if with_success else 7, 4), squeeze=False)
    ax = axes[0, 0]
    for algo in algos:
        label, color = LABELS[algo]
        rs = [runs[(algo, s)] for s in seeds if (algo, s) in runs]
        if not rs:
            continue
        n = min(len(r["eval_returns"]) for r in rs)
        x = np.array(rs[0]["eval_steps"][:n])
        y = np.array([r["eval_returns"][:n] for r in rs])
        ax.plot(x, y.mean(0), label=f"{label}, {len(rs)} seeds", color=color)
        ax.fill_between(x, y.mean(0) - y.std(0), y.mean(0) + y.std(0), color=color, alpha=0.2)
        table["algos"][algo] = {
            "final_return_mean": float(y[:, -1].mean()),
            "final_return_std": float(y[:, -1].std()),
            "final_returns": [float(v) for v in y[:, -1]],
            # mean over all evaluations and seeds: the area under the learning curve / steps
            "curve_mean_return": float(y.mean()),
            "steps_per_second_mean": float(np.mean([r["steps_per_second"] for r in rs])),
            "labels": [r.get("labels") for r in rs],
            # PbRL only: queries + reward training + relabeling, and the last session's epochs
            "feedback_seconds": [r.get("feedback_seconds") for r in rs],
            "train_seconds": [r["train_seconds"] for r in rs],
            "last_session_epochs": [r.get("last_session", {}).get("epochs") for r in rs],
        }
        if all("eval_success_rates" in r for r in rs):
            rates = np.array([r["eval_success_rates"][:n] for r in rs])
            table["algos"][algo].update(
                final_success_rate_mean=float(rates[:, -1].mean()),
                final_success_rates=[float(v) for v in rates[:, -1]],
                # 20-episode evaluations are noisy (one episode = 5 points): the last three, averaged
                last_3_evals_success_rate_mean=float(rates[:, -3:].mean()),
                # per seed, the first evaluation at or above SUCCESS_THRESHOLD (None: never)
                first_step_at_success_threshold=[
                    int(x[np.argmax(row >= SUCCESS_THRESHOLD)]) if (row >= SUCCESS_THRESHOLD).any() else None for row in rates
                ],
            )
            axes[0, 1].plot(x, 100 * rates.mean(0), label=f"{label}, {len(rs)} seeds", color=color)
            axes[0, 1].fill_between(x, 100 * rates.min(0), 100 * rates.max(0), color=color, alpha=0.2)
    for s in seeds:
        if ("pbrl", s) in runs and ("sac", s) in runs:
            p, q = runs[("pbrl", s)], runs[("sac", s)]
            table["per_seed"].append(
                {
                    "seed": s,
                    "pbrl_final_return": p["eval_returns"][-1],
                    "sac_final_return": q["eval_returns"][-1],
                    "return_ratio": p["eval_returns"][-1] / q["eval_returns"][-1],
                    "pbrl_steps_per_second": p["steps_per_second"],
                    "sac_steps_per_second": q["steps_per_second"],
                    "speed_ratio": p["steps_per_second"] / q["steps_per_second"],
                }
            )
    if "pbrl" in table["algos"] and "sac" in table["algos"]:
        table["return_ratio"] = table["algos"]["pbrl"]["final_return_mean"] / table["algos"]["sac"]["final_return_mean"]
        table["speed_ratio"] = float(np.mean([row["speed_ratio"] for row in table["per_seed"]]))
    from sb3_teampref.evaluation import team_sanity_band

    band = team_sanity_band(env_id, n_episodes=5 if DOMAINS[env_id].family == "mujoco" else 20)
    table["sanity_band"] = band
    if "expert_ai" in band:
        ax.axhline(band["expert_ai"]["mean"], color="gray", ls="--", lw=1, label="expert's own AI half")
    ax.axhline(band["random_ai"]["mean"], color="gray", ls=":", lw=1, label="random AI agent")
    if "return_ratio" in table:
        # Returns can be negative (MA Highway): the share of SAC's gain over the random AI agent.
        floor = band["random_ai"]["mean"]
        gains = [table["algos"][a]["final_return_mean"] - floor for a in ("pbrl", "sac")]
        table["gain_ratio_over_random_ai"] = gains[0] / gains[1]
    if all("final_success_rate_mean" in table["algos"].get(a, {}) for a in ("pbrl", "sac")):
        pbrl, sac = table["algos"]["pbrl"], table["algos"]["sac"]
        table["success_threshold"] = SUCCESS_THRESHOLD
        table["success_ratio"] = pbrl["final_success_rate_mean"] / max(sac["final_success_rate_mean"], 1e-9)
        table["last_3_evals_success_ratio"] = pbrl["last_3_evals_success_rate_mean"] / max(
            sac["last_3_evals_success_rate_mean"], 1e-9
        )
    if with_success:
        if "expert_ai" in band and "success_rate" in band["expert_ai"]:
            axes[0, 1].axhline(100 * band["expert_ai"]["success_rate"], color="gray", ls="--", lw=1, label="expert's own AI half")
        axes[0, 1].axhline(100 * SUCCESS_THRESHOLD, color="gray", ls=":", lw=1, label=f"{SUCCESS_THRESHOLD:.0%}")
        axes[0, 1].set_xlabel("env steps")
        axes[0, 1].set_ylabel("success rate, % (band: min to max over seeds)")
        axes[0, 1].set_ylim(-3, 100)  # a curve at 0 % stays visible
        axes[0, 1].legend(loc="upper left", fontsize="small")
    ax.set_xlabel("env steps")
    ax.set_ylabel("true team return (default human)")
    ax.set_title(f"{env_id}, Specified Orchestration")
    ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    methods = [a for a in algos if a != "sac" and a in table["algos"]]
    if len(methods) > 1:
        table["method_ranking"] = sorted(methods, key=lambda a: -table["algos"][a]["final_return_mean"])
    stem = "pbrl_vs_sac" if "sac" in algos else "methods"
    fig.savefig(RESULTS / f"{stem}_{env_id}.png", dpi=120)
    (RESULTS / f"{stem}_{env_id}.json").write_text(json.dumps(table, indent=2) + "\n")
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="MAHalfCheetah-v0")
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--eval-freq", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--algos", nargs="+", default=["pbrl", "sac"], choices=sorted(LABELS))
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--jobs", type=int, default=None, help="runs at once (default: the number of --algos)")
    parser.add_argument("--run", nargs=2, metavar=("ALGO", "SEED"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    from sb3_teampref.envs import resolve_env_id

    env_id = resolve_env_id(args.env)
    runs = RUNS / env_id
    runs.mkdir(parents=True, exist_ok=True)

    if args.run:
        algo, seed = args.run[0], int(args.run[1])
        checkpoint = CHECKPOINTS / env_id / default_human(env_id) / f"{algo}_seed{seed}"
        result = run_one(env_id, algo, seed, args.steps, args.eval_freq, args.eval_episodes, checkpoint)
        (runs / f"{algo}_seed{seed}.json").write_text(json.dumps(result, indent=2) + "\n")
        return
    if not args.report_only:
        # Runs start in batches of --jobs, in seed order; by default a batch is the algorithms of
        # one seed, side by side, so their speed ratios are measured under the same load.
        done = finished_runs(env_id, args.steps)
        pending = [(algo, seed) for seed in args.seeds for algo in args.algos if (algo, seed) not in done]
        jobs = args.jobs or len(args.algos)
        for start in range(0, len(pending), jobs):
            procs = []
            for algo, seed in pending[start : start + jobs]:
                cmd = [sys.executable, __file__, "--env", env_id, "--run", algo, str(seed), "--steps", str(args.steps)]
                cmd += ["--eval-freq", str(args.eval_freq), "--eval-episodes", str(args.eval_episodes)]
                procs.append(subprocess.Popen(cmd))
            for p in procs:
                if p.wait() != 0:
                    raise SystemExit(f"benchmark run failed: {p.args}")
    table = aggregate(env_id, args.steps, args.seeds, args.algos)
    print(json.dumps({k: v for k, v in table.items() if k != "pbrl_kwargs"}, indent=2))


if __name__ == "__main__":
    main()
