"""Benchmark: SB3 SAC vs FastSAC vs TeamPbrlSAC, steps per second and the update's FLOP rate.

Part 1, learning: one subprocess per (env, contender), all started together, one torch thread
each, so their ratios are measured under the same machine load. HalfCheetah-v5: SB3 SAC and
FastSAC; MAHalfCheetah-v0: SB3 SAC and FastSAC on the true team reward, and TeamPbrlSAC with the
``cpu`` profile's PEBBLE schedule (feedback every 5 000 steps, 50 queries, 1 000
labels, 5 000 pre-training steps after 1 000 seed steps). Steps per second are reported over the
whole run and over the training phase (after the 1 000 random seed steps). With the default
2 000 steps TeamPbrlSAC is in PEBBLE's state-entropy pre-training throughout; ``--steps 8000``
reaches its first feedback session. Every model, here and in part 2, comes from the run builder
that grid cells, ``sb3-teampref train`` and the quickstart use (:func:`contender_model`), so a
contender is what a user's run of it is: SB3 SAC and FastSAC are the reference methods ``sac``
and ``fastsac``, on HalfCheetah-v5 the single-agent team (no human; the base env's steps).

Part 2, the update alone (in this process): SB3's ``SAC.train(1)`` and ``FastSAC.train(1)``
interleaved in rounds on the same replay data, at HalfCheetah's sizes (2 x 256 networks, batch
256) and at the paper profile (2 x 1024, batch 1024). Each update's matmul FLOPs are counted
from its GEMMs; the machine's matmul rate is measured by timing those same GEMMs alone.

``--envs`` picks the rows (MAHighwayRight-v0 runs the three contenders, TeamPbrlSAC with its
Table 6 schedule: 1 000 seed and 1 000 pre-training steps, then 25 queries every 500 steps);
``--profile`` adds, per run, where the time went: wall clocks around the SAC update, feedback
sessions, env steps, action selection and replay-buffer writes, and the rest.

Two more contenders (issue 36, item 2), FastSAC with ``manual_backward``: ``manual`` (hand-written
gradients, no autograd graph) and ``compiled`` (the same through ``torch.compile``, compiled at
the first update, in-process with one compile thread, its compile time counted in the run and
reported as ``compile_seconds``). Every run and update also records CPU seconds (this process's
``time.process_time``), whose ratios hold on loaded cores where wall clocks do not.

Usage::

    python benchmarks/sac_speed.py                 # about 5 minutes on 2 busy cores
    python benchmarks/sac_speed.py --steps 8000    # through TeamPbrlSAC's first feedback session
    python benchmarks/sac_speed.py --envs MAHighwayRight-v0 --algos sac pbrl --steps 3000 \
        --profile --skip-update --name highway_train_speed
    python benchmarks/sac_speed.py --envs MAHalfCheetah-v0 --algos fastsac manual compiled \
        --steps 3000 --name sac_speed_manual_idle      # issue 36's targets, on idle cores

Writes ``benchmarks/results/<name>.json`` and ``.png`` (``--name`` defaults to ``sac_speed``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
# torch.compile in this process, on one thread: its compile time is this process's CPU time.
os.environ.setdefault("TORCHINDUCTOR_COMPILE_THREADS", "1")
LEARNING_STARTS = 1000
#: TeamPbrlSAC's cpu PEBBLE schedule on MuJoCo (the cpu profile's: zoo_configs/team_pbrl_sac.yml).
PBRL_KWARGS = dict(feedback_freq=5000, queries_per_session=50, max_labels=1000, unsupervised_steps=5000)
RUNS = {
    "HalfCheetah-v5": ["sac", "fastsac", "manual", "compiled"],
    "MAHalfCheetah-v0": ["sac", "fastsac", "manual", "compiled", "pbrl"],
    "MAHighwayRight-v0": ["sac", "fastsac", "pbrl"],
}
DEFAULT_ENVS = ["HalfCheetah-v5", "MAHalfCheetah-v0"]
#: TeamPbrlSAC's schedule per env: the cpu PEBBLE schedule on MuJoCo, Table 6's on MA Highway.
PBRL_SCHEDULES = {"MAHighwayRight-v0": {}}
LABELS = {
    "sac": "SB3 SAC",
    "fastsac": "FastSAC",
    "manual": "FastSAC, manual_backward",
    "compiled": "FastSAC, manual_backward compiled",
    "pbrl": "TeamPbrlSAC (PEBBLE)",
}
#: FastSAC's ``manual_backward`` per contender.
MANUAL = {"fastsac": False, "manual": True, "compiled": "compile"}
#: Default contenders (``compiled`` is asked for by name: its compile takes minutes on a busy CPU).
DEFAULT_ALGOS = ["sac", "fastsac", "manual", "pbrl"]
#: Update-alone profiles: (net width, depth, batch size).
PROFILES = {"2 x 256, batch 256": (256, 2, 256), "paper: 2 x 1024, batch 1024": (1024, 2, 1024)}
#: ``--profile``: where a run's time went, timed around these methods (module, class, method).
PROFILE_PARTS = {
    "SAC update": [("sb3_teampref.algorithms.fast_sac", "FastSAC", "train"), ("stable_baselines3", "SAC", "train")],
    "feedback sessions": [("sb3_teampref.algorithms.reward_model_callback", "RewardModelCallback", "feedback_session")],
    "env steps": [("stable_baselines3.common.vec_env", "DummyVecEnv", "step_wait")],
    "action selection": [("stable_baselines3.common.off_policy_algorithm", "OffPolicyAlgorithm", "_sample_action")],
    "replay-buffer writes": [("stable_baselines3.common.off_policy_algorithm", "OffPolicyAlgorithm", "_store_transition")],
}


def time_parts() -> dict[str, float]:
    """Wrap the methods of :data:`PROFILE_PARTS` with wall clocks (in this run's process only);
    return the dict that fills with each part's seconds. A timer costs about a microsecond a
    call, unlike cProfile, which slows Python-heavy code (highway-env) far more than torch's."""
    import importlib

    seconds = dict.fromkeys(PROFILE_PARTS, 0.0)
    for part, targets in PROFILE_PARTS.items():
        for module, cls_name, method in targets:
            cls = getattr(importlib.import_module(module), cls_name)
            original = cls.__dict__.get(method)
            if original is None:
                continue

            def timed(*args, _original=original, _part=part, **kwargs):
                t0 = time.perf_counter()
                try:
                    return _original(*args, **kwargs)
                finally:
                    seconds[_part] += time.perf_counter() - t0

            setattr(cls, method, timed)
    return seconds


def contender_model(env_id: str, algo: str, overrides: dict | None = None):
    """A contender's model, built as a user's run is: by the run builder
    (:func:`~sb3_teampref.zoo.run_builder.build_run`), with no profile (the learner's own defaults:
    SB3 SAC's 2 x 256 networks and batch 256) and seed 0. SB3 SAC and FastSAC are the reference
    methods ``sac`` and ``fastsac`` on the true team reward: on ``HalfCheetah-v5`` the
    single-agent team (``TeamEnv`` with no human, the base env's steps unchanged), as a grid's
    reference cell gets it. ``manual`` and ``compiled`` are FastSAC with its ``manual_backward``
    argument (:data:`MANUAL`), one more override; ``pbrl`` is TeamPbrlSAC (PEBBLE) with
    :data:`PBRL_SCHEDULES`' schedule for the env.

    :param env_id: the env's id (a key of :data:`RUNS`).
    :param algo: the contender (a key of :data:`LABELS`).
    :param overrides: hyperparameters over ``learning_starts`` (and the PEBBLE schedule).
    """
    from sb3_teampref.zoo.run_builder import build_run

    if algo not in LABELS:
        raise ValueError(f"contender {algo!r} is none of {list(LABELS)}")
    if algo == "pbrl":
        schedule = {"learning_starts": LEARNING_STARTS, **PBRL_SCHEDULES.get(env_id, PBRL_KWARGS), **(overrides or {})}
        return build_run(env_id, None, "pebble", 0, profile=None, overrides=schedule)
    method = "sac" if algo == "sac" else "fastsac"
    manual = {} if method == "sac" else {"manual_backward": MANUAL[algo]}
    return build_run(
        env_id, None, method, 0, profile=None, overrides={"learning_starts": LEARNING_STARTS, **manual, **(overrides or {})}
    )


def run_one(env_id: str, algo: str, steps: int, profile: bool = False) -> dict:
    """Train one contender for ``steps`` env steps; return its timing (and, with ``profile``,
    where the time went)."""

    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback

    th.set_num_threads(1)
    parts = time_parts() if profile else None

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start = self.train_start = time.perf_counter()
            self.cpu_start = self.train_cpu_start = time.process_time()

        def _on_step(self) -> bool:
            if self.num_timesteps == LEARNING_STARTS:
                self.train_start, self.train_cpu_start = time.perf_counter(), time.process_time()
            return True

    model = contender_model(env_id, algo)
    compile_seconds = _time_first_update(model) if algo == "compiled" else None
    clock = Clock()
    with warnings.catch_warnings():
        # Short runs end in TeamPbrlSAC's pre-training, on purpose: no feedback session yet.
        warnings.filterwarnings("ignore", message=".*before the first feedback session", category=UserWarning)
        model.learn(steps, callback=clock)
    end, cpu_end = time.perf_counter(), time.process_time()
    result = {
        "env": env_id,
        "algo": algo,
        "steps": steps,
        "seconds": end - clock.start,
        "steps_per_second": steps / (end - clock.start),
        "training_steps_per_second": (steps - LEARNING_STARTS) / (end - clock.train_start),
        "cpu_seconds": cpu_end - clock.cpu_start,
        "training_steps_per_cpu_second": (steps - LEARNING_STARTS) / (cpu_end - clock.train_cpu_start),
        "compile_seconds": compile_seconds,
        "gradient_steps": int(model._n_updates),
        "torch_threads": th.get_num_threads(),
    }
    if algo == "pbrl":
        result["feedback_sessions"] = model.feedback_sessions
        result["feedback_seconds"] = model.feedback_seconds
        result["labels"] = model.preferences.n_labelled
    if parts is not None:
        result["profile"] = {"seconds_by_part": {**parts, "the rest": max(0.0, end - clock.start - sum(parts.values()))}}
    return result


def _children_cpu() -> float:
    """CPU seconds of this process's finished children (the C++ compiler ``torch.compile`` runs)."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _time_first_update(model) -> dict[str, float]:
    """Time ``model``'s first ``train()`` call (where ``torch.compile`` compiles) when it comes;
    return the dict its wall and CPU seconds go into."""
    seconds: dict[str, float] = {}
    train = model.train

    def first_train(*args, **kwargs):
        wall, cpu, children = time.perf_counter(), time.process_time(), _children_cpu()
        try:
            return train(*args, **kwargs)
        finally:
            seconds.update(
                wall=time.perf_counter() - wall, cpu=time.process_time() - cpu, compiler_cpu=_children_cpu() - children
            )
            model.train = train  # the later calls untimed

    model.train = first_train
    return seconds


def learn_side_by_side(
    steps: int, envs: list[str], profile: bool = False, name: str = "sac_speed", algos: list[str] | None = None
) -> list[dict]:
    """Every (env, contender) run of ``envs`` (of ``algos``: all) in its own process, all started together."""
    out = RESULTS / f"{name}_runs"
    out.mkdir(parents=True, exist_ok=True)
    procs = []
    for env_id in envs:
        for algo in [a for a in RUNS[env_id] if algos is None or a in algos]:
            path = out / f"{env_id}_{algo}.json"
            cmd = [sys.executable, __file__, "--run", env_id, algo, "--steps", str(steps), "--out", str(path)]
            cmd += ["--profile"] if profile else []
            procs.append((subprocess.Popen(cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}), path))
    results = []
    for proc, path in procs:
        if proc.wait() != 0:
            raise SystemExit(f"benchmark run failed: {proc.args}")
        results.append(json.loads(path.read_text()))
        path.unlink()
    out.rmdir()
    return results


# ---------------------------------------------------------------------- part 2: the update alone
def update_gemms(obs_dim: int, act_dim: int, width: int, depth: int, batch: int, fast: bool, n_critics: int = 2) -> list:
    """The ``(m, k, n)`` matmuls of one SAC gradient step (``fast``: FastSAC's, else SB3's)."""
    actor = [obs_dim] + [width] * depth
    critic = [obs_dim + act_dim] + [width] * depth + [1]
    actor_layers = list(itertools.pairwise(actor)) + [(width, act_dim)] * 2  # trunk, mu, log_std
    critic_layers = list(itertools.pairwise(critic))

    def forward(layers):
        return [(batch, i, o) for i, o in layers]

    def backward(layers, weights=True, first_input=False):
        g = [(o, batch, i) for i, o in layers] if weights else []  # dW
        return g + [(batch, o, i) for j, (i, o) in enumerate(layers) if j > 0 or first_input]  # dX

    gemms = forward(actor_layers) * 2  # actor on s and s'
    gemms += forward(critic_layers) * 2 * n_critics  # target critics on s', critics on (s, a)
    gemms += backward(critic_layers) * n_critics  # critic loss
    if fast:
        # Actor-loss pass: first layer split into observation and action columns, no critic dW,
        # only the action columns differentiated.
        first = [(batch, obs_dim, width), (batch, act_dim, width)]
        rest = critic_layers[1:]
        gemms += (first + forward(rest) + [(batch, width, act_dim)] + backward(rest, weights=False, first_input=True)) * n_critics
    else:
        gemms += (forward(critic_layers) + backward(critic_layers, first_input=True)) * n_critics
    trunk_and_heads = actor_layers
    gemms += [(o, batch, i) for i, o in trunk_and_heads]  # actor dW
    gemms += [(batch, o, i) for j, (i, o) in enumerate(trunk_and_heads) if j > 0]  # actor dX
    return gemms


def gemm_seconds(m: int, k: int, n: int, reps: int = 5) -> float:
    """Best time of one ``(m, k) @ (k, n)`` float32 matmul."""
    import torch as th

    a, b = th.randn(m, k), th.randn(k, n)
    th.mm(a, b)
    best = float("inf")
    for _ in range(reps):
        start = time.perf_counter()
        th.mm(a, b)
        best = min(best, time.perf_counter() - start)
    return best


def update_alone(
    rounds_small: int, rounds_paper: int, extras: list[str] | None = None, profiles: list[str] | None = None
) -> dict:
    """SB3 SAC vs FastSAC (and ``extras``: ``manual``, ``compiled``), one gradient step,
    interleaved in rounds; wall and CPU milliseconds, FLOPs and matmul bound."""
    import torch as th
    from stable_baselines3.common.logger import configure

    th.set_num_threads(1)
    obs_dim = act_dim = 0
    table = {}
    contenders = ["sac", "fastsac", *(extras or [])]
    for name, (width, depth, batch) in PROFILES.items():
        if profiles is not None and name not in profiles:
            continue
        models = {}
        compile_seconds = {}
        for algo in contenders:
            net = {"buffer_size": 5000, "policy_kwargs": {"net_arch": [width] * depth}}
            model = contender_model("HalfCheetah-v5", algo, net)
            obs_dim, act_dim = model.observation_space.shape[0], model.action_space.shape[0]
            model.set_logger(configure(None, []))
            rng, buf, n = np.random.default_rng(0), model.replay_buffer, 4000
            buf.observations[:n] = rng.normal(size=(n, 1, obs_dim))
            buf.next_observations[:n] = rng.normal(size=(n, 1, obs_dim))
            buf.actions[:n] = rng.uniform(-1, 1, size=(n, 1, act_dim))
            buf.rewards[:n] = rng.normal(size=(n, 1))
            buf.pos = n
            wall, cpu, children = time.perf_counter(), time.process_time(), _children_cpu()
            model.train(1, batch)  # warm-up (and compile)
            compile_seconds[algo] = {
                "wall": time.perf_counter() - wall,
                "cpu": time.process_time() - cpu,
                "compiler_cpu": _children_cpu() - children,
            }
            models[algo] = model
        rounds = rounds_small if width <= 256 else rounds_paper
        iters = 5 if width <= 256 else 1
        times: dict[str, list[float]] = {algo: [] for algo in models}
        cpu_times: dict[str, list[float]] = {algo: [] for algo in models}
        for _ in range(rounds):
            for algo, model in models.items():
                wall, cpu = _repeat(model, batch, iters)
                times[algo].append(wall)
                cpu_times[algo].append(cpu)
        row = {"width": width, "depth": depth, "batch": batch, "rounds": rounds}
        for algo in models:
            gemms = update_gemms(obs_dim, act_dim, width, depth, batch, fast=algo != "sac")
            flops = sum(2 * m * k * n for m, k, n in gemms)
            bound = sum(gemm_seconds(m, k, n) for m, k, n in gemms)
            ms = 1e3 * statistics.median(times[algo])
            row[algo] = {
                "ms_per_update": ms,
                "cpu_ms_per_update": 1e3 * statistics.median(cpu_times[algo]),
                "first_update_seconds": compile_seconds[algo],
                "gflop_per_update": flops / 1e9,
                "achieved_gflops": flops / 1e6 / ms,
                "matmul_bound_ms": 1e3 * bound,
                "machine_matmul_gflops": flops / 1e9 / bound,
                "share_of_matmul_bound": 1e3 * bound / ms,
            }
        row["speedup"] = row["sac"]["ms_per_update"] / row["fastsac"]["ms_per_update"]
        for algo in models:
            row[algo]["speedup"] = row["sac"]["ms_per_update"] / row[algo]["ms_per_update"]
            row[algo]["cpu_speedup"] = row["sac"]["cpu_ms_per_update"] / row[algo]["cpu_ms_per_update"]
        # SB3's FLOPs over FastSAC's time: the rate at which FastSAC gets SB3's update done.
        row["fastsac"]["sb3_equivalent_gflops"] = row["sac"]["gflop_per_update"] * 1e3 / row["fastsac"]["ms_per_update"]
        table[name] = row
        print(
            f"{name}: "
            + ", ".join(f"{LABELS[a]} {row[a]['ms_per_update']:.1f} ms ({row[a]['cpu_ms_per_update']:.1f} CPU)" for a in models),
            flush=True,
        )
    return table


def _repeat(model, batch: int, iters: int) -> tuple[float, float]:
    """Wall and CPU seconds of one update, over ``iters`` updates."""
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(iters):
        model.train(1, batch)
    return (time.perf_counter() - start) / iters, (time.process_time() - cpu) / iters


# ---------------------------------------------------------------------- report
def plot(result: dict, name: str = "sac_speed") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    second = "update_alone" if result["update_alone"] else "profile" if result["profiled"] else None
    fig, axes = plt.subplots(1, 2 if second else 1, figsize=(11 if second else 5.5, 4), squeeze=False)
    ax1 = axes[0][0]
    colors = {"sac": "tab:orange", "fastsac": "tab:green", "manual": "tab:purple", "compiled": "tab:red", "pbrl": "tab:blue"}
    envs = list(result["learning"])
    present = [algo for algo in LABELS if any(algo in result["learning"][env_id] for env_id in envs)]
    width = 0.8 / max(1, len(present))
    for j, algo in enumerate(present):
        xs, ys = [], []
        for i, env_id in enumerate(envs):
            row = result["learning"][env_id].get(algo)
            if row is not None:
                xs.append(i + (j - (len(present) - 1) / 2) * width)
                ys.append(row["training_steps_per_second"])
        ax1.bar(xs, ys, width=width, color=colors[algo], label=LABELS[algo])
    ax1.set_xticks(range(len(envs)), envs)
    ax1.set_ylabel("env steps / s after the seed steps (1 thread)")
    ax1.set_title(f"learn(), side by side, {result['steps']} steps")
    ax1.set_ylim(top=1.3 * ax1.get_ylim()[1])  # room for the legend
    ax1.legend(loc="upper left", fontsize="small")
    if second == "profile":
        ax2 = axes[0][1]
        rows = [
            (f"{env_id}\n{LABELS[algo]}", row["profile"]["seconds_by_part"])
            for env_id in envs
            for algo, row in result["learning"][env_id].items()
        ]
        left = np.zeros(len(rows))
        for k, part in enumerate([*PROFILE_PARTS, "the rest"]):
            vals = np.array([parts[part] for _, parts in rows])
            ax2.barh(range(len(rows)), vals, left=left, label=part, color=plt.get_cmap("Set2")(k))
            left += vals
        ax2.set_yticks(range(len(rows)), [label for label, _ in rows], fontsize=7)
        ax2.set_xlabel("seconds of the run (timed parts)")
        ax2.set_title("where the time goes")
        ax2.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3)
    if second != "update_alone":
        fig.tight_layout()
        fig.savefig(RESULTS / f"{name}.png", dpi=120)
        return
    ax2 = axes[0][1]
    names = list(result["update_alone"])
    keys = [a for a in LABELS if a in result["update_alone"][names[0]]]
    bars = [(a, LABELS[a], colors[a]) for a in keys] + [("bound", "FastSAC's matmuls alone", "gray")]
    width = 0.8 / len(bars)
    for j, (key, label, color) in enumerate(bars):
        vals = [
            result["update_alone"][n]["fastsac"]["matmul_bound_ms"]
            if key == "bound"
            else result["update_alone"][n][key]["ms_per_update"]
            for n in names
        ]
        base = [result["update_alone"][n]["sac"]["ms_per_update"] for n in names]
        offset = (j - (len(bars) - 1) / 2) * width
        ax2.bar(np.arange(len(names)) + offset, np.array(vals) / np.array(base), width=width, color=color, label=label)
    ax2.set_xticks(range(len(names)), names)
    ax2.set_ylabel("time per gradient step / SB3 SAC's")
    ax2.set_title("the update alone (1 thread)")
    ax2.set_ylim(top=1.3 * ax2.get_ylim()[1])
    ax2.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    fig.savefig(RESULTS / f"{name}.png", dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="env steps per learning run (default 2000)")
    parser.add_argument("--rounds", type=int, default=10, help="rounds of the 2 x 256 update timing")
    parser.add_argument("--paper-rounds", type=int, default=5, help="rounds of the 2 x 1024 update timing")
    parser.add_argument("--envs", nargs="+", default=DEFAULT_ENVS, choices=list(RUNS), help="rows of the learning part")
    parser.add_argument(
        "--algos",
        nargs="+",
        default=None,
        choices=list(LABELS),
        help="contenders (default: sac fastsac manual pbrl; sac always runs)",
    )
    parser.add_argument("--profile", action="store_true", help="time where each run's time goes (update, feedback, env, ...)")
    parser.add_argument("--skip-update", action="store_true", help="skip part 2, the update alone")
    parser.add_argument("--skip-paper", action="store_true", help="part 2 at 2 x 256 only (not the 2 x 1024 paper profile)")
    parser.add_argument("--name", default="sac_speed", help="file stem under benchmarks/results")
    parser.add_argument("--run", nargs=2, metavar=("ENV", "ALGO"), help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.steps <= LEARNING_STARTS:
        parser.error(f"--steps must exceed the {LEARNING_STARTS} seed steps")
    if args.run:
        Path(args.out).write_text(json.dumps(run_one(args.run[0], args.run[1], args.steps, args.profile)) + "\n")
        return

    load_before = os.getloadavg()
    algos = sorted({"sac", *(args.algos or DEFAULT_ALGOS)}, key=list(LABELS).index)
    runs = learn_side_by_side(args.steps, args.envs, args.profile, args.name, algos)
    learning: dict[str, dict] = {env_id: {} for env_id in args.envs}
    for run in runs:
        learning[run["env"]][run["algo"]] = run
    ratios = {}
    for env_id, rows in learning.items():
        for algo in ("fastsac", "manual", "compiled", "pbrl"):
            if algo in rows:
                ratios[f"{env_id}: {algo} / sac"] = {
                    key: rows[algo][key] / rows["sac"][key]
                    for key in ("steps_per_second", "training_steps_per_second", "training_steps_per_cpu_second")
                }
    extras = [algo for algo in algos if algo in ("manual", "compiled")]
    profiles = [next(iter(PROFILES))] if args.skip_paper else None
    update = {} if args.skip_update else update_alone(args.rounds, args.paper_rounds, extras, profiles)
    result = {
        "steps": args.steps,
        "learning_starts": LEARNING_STARTS,
        "pbrl_kwargs": {env_id: PBRL_SCHEDULES.get(env_id, PBRL_KWARGS) for env_id in args.envs},
        "profiled": args.profile,
        "cpu_count": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "note": (
            "Contenders ran side by side, one torch thread each; other processes may share the machine "
            "(see the load averages), which lowers every absolute number alike, not the ratios. On a "
            "loaded machine, compare the CPU-second ratios (training_steps_per_cpu_second, cpu_ms_per_update)."
        ),
        "learning": learning,
        "ratios_vs_sb3_sac": ratios,
        "update_alone": update,
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(result, indent=2) + "\n")
    plot(result, args.name)
    print(f"load average before {load_before[0]:.1f}, after {result['load_average_after'][0]:.1f} on {os.cpu_count()} cores")
    print(
        "| env | contender | steps/s | training steps/s | ratio vs SB3 SAC (training) | training steps / CPU s | ratio (CPU) |"
        "\n|---|---|---|---|---|---|---|"
    )
    for env_id, rows in learning.items():
        for algo, row in rows.items():
            ratio = row["training_steps_per_second"] / rows["sac"]["training_steps_per_second"]
            cpu_ratio = row["training_steps_per_cpu_second"] / rows["sac"]["training_steps_per_cpu_second"]
            rates = f"{row['steps_per_second']:.1f} | {row['training_steps_per_second']:.1f}"
            cpu = f"{row['training_steps_per_cpu_second']:.1f} | {cpu_ratio:.2f}x"
            print(f"| {env_id} | {LABELS[algo]} | {rates} | {ratio:.2f}x | {cpu} |")
    if args.profile:
        print("\n| env | contender | " + " | ".join([*PROFILE_PARTS, "the rest"]) + " |")
        print("|---|---|" + "---|" * (len(PROFILE_PARTS) + 1))
        for env_id, rows in learning.items():
            for algo, row in rows.items():
                parts = row["profile"]["seconds_by_part"]
                print(f"| {env_id} | {LABELS[algo]} | " + " | ".join(f"{v:.1f} s" for v in parts.values()) + " |")
    if not update:
        return
    print(
        "\n| update alone | contender | ms / step | GFLOP / step | GFLOP/s | matmul GFLOP/s, same GEMMs | share of matmul bound |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, row in update.items():
        for algo in [a for a in LABELS if a in row]:
            r = row[algo]
            print(
                f"| {name} | {LABELS[algo]} | {r['ms_per_update']:.1f} | {r['gflop_per_update']:.2f} | "
                f"{r['achieved_gflops']:.0f} | {r['machine_matmul_gflops']:.0f} | {r['share_of_matmul_bound']:.0%} |"
            )
        for algo in [a for a in LABELS if a in row and a != "sac"]:
            speedups = f"{row[algo]['speedup']:.2f}x / {row[algo]['cpu_speedup']:.2f}x"
            print(f"| {name} | {LABELS[algo]} speed-up, wall / CPU | {speedups} | | | | |")


if __name__ == "__main__":
    main()
