"""Benchmark: the MA Highway reward-model probe, offline, no RL (issue 33).

Chooses among fixes for PbRL on MA Highway before spending core-hours on RL. It fits the
package's reward ensemble (:class:`~sb3_teampref.rewards.reward_model.RewardEnsemble`, PEBBLE's
3 x 256 tanh MLPs) offline, session by session as the reward-model callback does (the first
session uniform, the later ones through the named query sampler, the reward model retrained
after each), on labels from a package teacher, and scores it on held-out data.

**Data.** Episodes of the team env with its default human, in which the AI acts randomly with
probability ``eps`` and as the expert's AI half otherwise (the expert is the trained oracle
whose AI half ships with the domain): ``eps = 1`` is the random AI of early training, ``eps =
0`` the expert, and the levels between stand in for checkpoints in between. Made once with
fixed reset seeds and cached (``--cache``); the same seeds give the same data.

**Candidates** (``CANDIDATES``): where the labelled pairs come from (``data``: ``early``, the
random AI only, as Table 6's schedule is spent by step 17 500; ``spread``, sessions that move
from the random AI towards the expert, as labels spread over training would see), the teacher's
rule for exact ties (``random``: B-Pref's coin flip; ``equal``: 0.5), whether pairs of two
segments wholly in the crash state are kept, the segment length, and the query sampler.

**Scores**, on held-out episodes (other seeds) at ``eps`` = 0, 0.25, 0.5 and 1:

* the share of exact ties among the queried pairs, and among them the wholly-crashed pairs;
* the learned reward's mean for each of Table 5's reward classes (``by_true_reward``);
* Spearman and Pearson of the learned against the true reward, per step;
* preference accuracy on 2 000 held-out pairs of segments whose true returns differ;
* whether the goal class (+1) ranks above every other class;
* the learned reward's scale: its std over the held-out steps divided by the true reward's
  (``scale_ratio``; Spearman and the ranking are blind to it, SAC is not);
* how much the learned reward moves with the AI's action at a fixed state outside the crash
  (``action_spread``: max minus min over 64 random AI actions, mean over 400 held-out steps;
  Table 5's reward is a function of the state, so its own spread is 0).
* the learned reward's error within a reward class, over the steps outside the crash state:
  the share of its variance that Table 5's class explains (``driving_class_r2``; 1 for a
  function of the class, at any scale) and the pooled std within a class (``driving_within_std``).

**RL-trained reward models** (``--models``): the same scores for the reward ensembles of
finished runs (a grid cell's ``model.zip``, ``TeamPbrlSAC.load``), on the same held-out steps,
labelled by the cell's path (``<spec>/<env>/<condition>/<method>/seed_<k>``, the grid folder first),
and, in the crash state, whether the AI agent could buy learned reward there by its action (the
reward model reads the joint action): the learned reward on 500 held-out crash steps at the
recorded actions, at the run's own policy's action, and the mean over those steps of the best of
64 uniform random AI actions (``crash_state``).

Usage::

    python benchmarks/highway_reward_probe.py                       # every candidate
    python benchmarks/highway_reward_probe.py --candidates table6 spread_equal
    python benchmarks/highway_reward_probe.py --models runs/highway_learning_cpu/*/*/*/seed_*/model.zip \
        --out benchmarks/results/highway_reward_probe_rl

Writes ``benchmarks/results/highway_reward_probe.json`` and ``.png`` (``--out`` sets the stem).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
ENV_ID = "MAHighwayRight-v0"
#: Share of random AI actions in each level of the training data (1: random AI, 0: the expert).
LEVELS = (1.0, 0.75, 0.5, 0.25, 0.0)
#: Held-out levels (as ../shared/tools/highway_reward_probe.py).
HELD_OUT_LEVELS = (0.0, 0.25, 0.5, 1.0)
TRAIN_SEED, HELD_OUT_SEED = 1000, 5000


@dataclass(frozen=True)
class Candidate:
    """One way to ask for labels and fit the reward model.

    :param data: ``"early"`` (every session from the random AI) or ``"spread"`` (sessions move
        through :data:`LEVELS`, from the random AI to the expert).
    :param ties: the teacher's rule for exact ties, ``"random"`` or ``"equal"``.
    :param drop_crashed_pairs: never query two segments that both lie wholly in the crash state.
    :param segment_length: steps per segment.
    :param query_sampler: the package sampler for sessions after the first.
    :param labels: the label budget.
    :param queries_per_session: labels per session (100, not Table 6's 25: a quarter of the
        refits keeps the probe to minutes; each refit trains up to 50 epochs on every label).
    :param state_only: the reward model reads the observation only (``state_only_reward``).
    :param ensemble_size: reward-model members (PEBBLE: 3).
    :param early_stop_accuracy: a refit stops once its training accuracy exceeds this (B-Pref:
        0.97; above 1, every refit runs all 50 epochs).
    :param weight_decay: Adam's L2 weight decay on the reward model (PEBBLE: 0).
    """

    data: str = "early"
    ties: str = "random"
    drop_crashed_pairs: bool = False
    segment_length: int = 30
    query_sampler: str = "disagreement"
    labels: int = 800
    queries_per_session: int = 100
    state_only: bool = False
    ensemble_size: int = 3
    early_stop_accuracy: float = 0.97
    weight_decay: float = 0.0


CANDIDATES: dict[str, Candidate] = {
    "table6": Candidate(),
    "table6_equal": Candidate(ties="equal"),
    "table6_no_crashed_pairs": Candidate(drop_crashed_pairs=True),
    "spread": Candidate(data="spread"),
    "spread_equal": Candidate(data="spread", ties="equal"),
    "spread_no_crashed_pairs": Candidate(data="spread", drop_crashed_pairs=True),
    "spread_equal_no_crashed_pairs": Candidate(data="spread", ties="equal", drop_crashed_pairs=True),
    "spread_equal_segment15": Candidate(data="spread", ties="equal", segment_length=15),
    "spread_equal_uniform": Candidate(data="spread", ties="equal", query_sampler="uniform"),
    "spread_equal_state_only": Candidate(data="spread", ties="equal", state_only=True),
    # Against the error within a reward class (the frozen-reward check's finding):
    "spread_equal_labels1600": Candidate(data="spread", ties="equal", labels=1600),
    "spread_equal_labels3200": Candidate(data="spread", ties="equal", labels=3200),
    "spread_equal_ensemble7": Candidate(data="spread", ties="equal", ensemble_size=7),
    "spread_equal_full_epochs": Candidate(data="spread", ties="equal", early_stop_accuracy=1.01),
    "spread_equal_weight_decay": Candidate(data="spread", ties="equal", weight_decay=1e-4),
}


def rollouts(env_id: str, episodes: int, eps: float, seed: int) -> dict[str, np.ndarray]:
    """Steps of ``episodes`` episodes from reset seeds ``seed, seed + 1, ...``: observations,
    joint actions, true rewards, the crash flag and the episode index."""
    import gymnasium as gym

    import sb3_teampref  # noqa: F401  (registers the envs)
    from sb3_teampref.envs.registry import DOMAINS, resolve_env_id
    from sb3_teampref.humans.policies import MLPActorHuman, oracle_path

    env_id = resolve_env_id(env_id)
    env, domain = gym.make(env_id), DOMAINS[env_id]
    split = env.get_wrapper_attr("action_split")
    expert = MLPActorHuman(oracle_path(domain.oracles[0]), dims=domain.agent_dims)
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    columns: dict[str, list] = {"observations": [], "joint_actions": [], "rewards": [], "crashed": [], "episode": []}
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            action = env.action_space.sample() if rng.random() < eps else expert(obs)
            next_obs, reward, terminated, truncated, info = env.step(action)
            columns["observations"].append(np.asarray(obs, np.float32).ravel())
            columns["joint_actions"].append(
                split.merge(np.asarray(action, np.float32), np.asarray(info["human_action"], np.float32))
            )
            columns["rewards"].append(reward)
            columns["crashed"].append(bool(info["crashed"]))
            columns["episode"].append(episode)
            obs, done = next_obs, terminated or truncated
    env.close()
    return {
        k: np.asarray(v, np.float32 if k in ("observations", "joint_actions", "rewards") else None) for k, v in columns.items()
    }


def load_data(env_id: str, episodes: int, held_out_episodes: int, cache: Path) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """Training levels and held-out levels, from the cache or rolled out (deterministic)."""
    key = f"{env_id}_{episodes}ep_{held_out_episodes}held"
    path = cache / f"{key}.npz"
    if path.exists():
        flat = dict(np.load(path))
    else:
        flat = {}
        for k, eps in enumerate(LEVELS):
            for name, v in rollouts(env_id, episodes, eps, TRAIN_SEED + 10_000 * k).items():
                flat[f"train/{eps}/{name}"] = v
        for k, eps in enumerate(HELD_OUT_LEVELS):
            for name, v in rollouts(env_id, held_out_episodes, eps, HELD_OUT_SEED + 100 * k).items():
                flat[f"held/{eps}/{name}"] = v
        cache.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **flat)
    data: dict[str, dict[str, dict[str, np.ndarray]]] = {"train": {}, "held": {}}
    for name, v in flat.items():
        part, eps, column = name.split("/")
        data[part].setdefault(eps, {})[column] = v
    return data


def segment_starts(steps: dict[str, np.ndarray], length: int) -> np.ndarray:
    """Start indices of segments that lie inside one episode."""
    episode = steps["episode"]
    starts = np.arange(len(episode) - length + 1)
    return starts[episode[starts] == episode[starts + length - 1]]


def cut_pairs(
    steps: dict[str, np.ndarray], starts: np.ndarray, n: int, length: int, rng: np.random.Generator, drop_crashed: bool
):
    """``n`` random pairs of segments as the package's ``SegmentPairs`` (optionally no pair of
    two wholly-crashed segments)."""
    from sb3_teampref.data.preferences import SegmentPairs

    chosen = np.zeros((0, 2), dtype=np.int64)
    while len(chosen) < n:
        pairs = rng.choice(starts, size=(2 * n, 2))
        if drop_crashed:
            wholly = np.array([[steps["crashed"][i : i + length].all() for i in pair] for pair in pairs])
            pairs = pairs[~wholly.all(axis=1)]
        chosen = np.concatenate([chosen, pairs])[:n]
    window = chosen[..., None] + np.arange(length)  # (n, 2, L)
    return SegmentPairs(
        observations=steps["observations"][window],
        joint_actions=steps["joint_actions"][window],
        true_rewards=steps["rewards"][window],
        buffer_indices=np.zeros((n, 2, 2), dtype=np.int64),
    ), window


def session_levels(candidate: Candidate, sessions: int) -> list[float]:
    """The data level of each session: the random AI throughout (``early``), or a walk from the
    random AI to the expert over the sessions (``spread``)."""
    if candidate.data == "early":
        return [LEVELS[0]] * sessions
    return [LEVELS[min(len(LEVELS) - 1, k * len(LEVELS) // sessions)] for k in range(sessions)]


def fit(candidate: Candidate, data: dict, seed: int) -> tuple[object, dict]:
    """The reward ensemble after all sessions of ``candidate``, and the label statistics."""
    import torch as th

    from sb3_teampref.data.preferences import PreferenceDataset
    from sb3_teampref.feedback.query_samplers import make_query_sampler
    from sb3_teampref.feedback.teachers import ScriptedTeacher
    from sb3_teampref.rewards.reward_model import RewardEnsemble

    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    L = candidate.segment_length
    teacher = ScriptedTeacher(ties=candidate.ties, seed=seed)
    sampler = make_query_sampler(candidate.query_sampler)
    first = data["train"][str(LEVELS[0])]
    obs_dim, act_dim = first["observations"].shape[-1], first["joint_actions"].shape[-1]
    model = RewardEnsemble(obs_dim, act_dim, ensemble_size=candidate.ensemble_size, reads_actions=not candidate.state_only)
    if candidate.weight_decay:
        model.optimizer = th.optim.Adam(model.parameters(), lr=model.learning_rate, weight_decay=candidate.weight_decay)
    dataset = PreferenceDataset(L, obs_dim, act_dim)
    sessions = -(-candidate.labels // candidate.queries_per_session)
    ties = crashed_ties = asked = 0
    for session, eps in enumerate(session_levels(candidate, sessions)):
        steps = data["train"][str(eps)]
        n = min(candidate.queries_per_session, candidate.labels - asked)
        per = 1 if session == 0 else sampler.candidates_per_query
        pool, window = cut_pairs(steps, segment_starts(steps, L), n * per, L, rng, candidate.drop_crashed_pairs)
        keep = np.arange(n) if session == 0 else sampler.select(pool, n, model, rng, dataset)
        queries = pool[keep]
        labels = teacher.label(queries)
        returns = queries.true_rewards.sum(-1)
        tied = returns[:, 0] == returns[:, 1]
        ties += int(tied.sum())
        crashed_ties += int((tied & steps["crashed"][window[keep]].all(axis=-1).all(axis=-1)).sum())
        dataset.add(queries, labels, session)
        model.train_on(dataset, max_epochs=50, early_stop_accuracy=candidate.early_stop_accuracy)
        asked += n
    return model, {"labels": asked, "sessions": sessions, "tie_share": ties / asked, "crashed_tie_share": crashed_ties / asked}


def score(model, data: dict, segment_length: int, seed: int) -> dict:
    """Per-step correlations and class means on the held-out steps, and preference accuracy."""
    from learned_reward_profile import reward_profile

    held = data["held"]
    obs = np.concatenate([h["observations"] for h in held.values()])
    actions = np.concatenate([h["joint_actions"] for h in held.values()])
    true = np.concatenate([h["rewards"] for h in held.values()])
    learned = model.predict(obs, actions)
    profile = reward_profile(learned, true)
    means = {row["true_reward"]: row["learned_mean"] for row in profile["by_true_reward"] if row["count"] > 5}
    goal = means.get("1")
    crashed = np.concatenate([h["crashed"] for h in held.values()])
    # Held-out preference accuracy: 2 000 pairs of segments whose true returns differ.
    rng = np.random.default_rng(seed + 1)
    steps = {
        "observations": obs,
        "joint_actions": actions,
        "rewards": true,
        "crashed": crashed,
        "episode": np.concatenate([h["episode"] + 1000 * k for k, h in enumerate(held.values())]),
    }
    pairs, _ = cut_pairs(steps, segment_starts(steps, segment_length), 6000, segment_length, rng, drop_crashed=False)
    returns = pairs.true_rewards.sum(-1)
    differ = returns[:, 0] != returns[:, 1]
    predicted = model.predict(pairs.observations[differ], pairs.joint_actions[differ]).sum(-1)
    correct = (predicted[:, 1] > predicted[:, 0]) == (returns[differ, 1] > returns[differ, 0])
    return {
        **profile,
        "action_spread": action_spread(model, data),
        **within_class(learned[~crashed], true[~crashed]),
        "scale_ratio": float(np.std(learned) / np.std(true)),
        "class_means": means,
        "goal_ranks_first": goal is not None and all(goal > v for k, v in means.items() if k != "1"),
        "preference_accuracy": float(correct[:2000].mean()),
        "preference_pairs": int(min(2000, differ.sum())),
    }


def within_class(learned: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """The learned reward's error within Table 5's reward classes, over held-out steps outside
    the crash state: the pooled std of ``r_hat`` within a class (``driving_within_std``) and the
    share of ``r_hat``'s variance that the class explains (``driving_class_r2``, the correlation
    ratio: 1 for a reward that is a function of the class, as the true one is, whatever its
    scale; 0 for one that ignores it)."""
    _, index = np.unique(true, return_inverse=True)
    means = np.bincount(index, learned) / np.bincount(index)
    within = float(np.mean((learned - means[index]) ** 2))
    total = float(np.var(learned))
    return {"driving_within_std": within**0.5, "driving_class_r2": 1.0 - within / total if total > 0 else 0.0}


def action_spread(model, data: dict, steps: int = 400, actions: int = 64) -> float:
    """How much the learned reward moves with the AI agent's action at a fixed state: the mean,
    over ``steps`` held-out steps outside the crash state (the first of each level), of the
    max minus the min of ``r_hat`` over ``actions`` uniform random AI halves (the human half as
    recorded). Table 5's reward is a function of the state; 0 for a state-only model."""
    from sb3_teampref.envs.registry import DOMAINS

    ai = list(DOMAINS[ENV_ID].agent_dims)
    rng = np.random.default_rng(0)
    held = data["held"]
    obs = np.concatenate([h["observations"] for h in held.values()])
    joint = np.concatenate([h["joint_actions"] for h in held.values()])
    index = rng.permutation(np.flatnonzero(~np.concatenate([h["crashed"] for h in held.values()])))[:steps]
    repeated = np.repeat(joint[index][:, None], actions, axis=1)
    repeated[..., ai] = rng.uniform(-1, 1, size=(len(index), actions, len(ai)))
    rewards = model.predict(np.repeat(obs[index][:, None], actions, axis=1), repeated)
    return float((rewards.max(axis=1) - rewards.min(axis=1)).mean())


def crash_state_actions(model, data: dict, steps: int = 500, actions: int = 64) -> dict[str, float]:
    """The learned reward in the crash state by the AI agent's action: at the recorded joint
    actions, with the AI half from ``model``'s policy (deterministic), and the best of
    ``actions`` uniform random AI halves per step (mean over the first ``steps`` held-out crash
    steps; the human half stays as recorded)."""
    held = data["held"]
    crashed = np.concatenate([h["crashed"] for h in held.values()])
    index = np.flatnonzero(crashed)[:steps]
    obs = np.concatenate([h["observations"] for h in held.values()])[index]
    recorded = np.concatenate([h["joint_actions"] for h in held.values()])[index]
    ai = np.asarray(model.action_split.agent_dims)
    rng = np.random.default_rng(0)

    def with_ai(ai_actions: np.ndarray) -> np.ndarray:
        joint = recorded.copy()
        joint[:, ai] = ai_actions
        return model.reward_model.predict(obs, joint)

    policy = with_ai(model.policy.predict(obs, deterministic=True)[0])
    best = np.max([with_ai(rng.uniform(-1, 1, size=(len(index), len(ai)))) for _ in range(actions)], axis=0)
    return {
        "steps": len(index),
        "recorded": float(model.reward_model.predict(obs, recorded).mean()),
        "policy": float(policy.mean()),
        "best_of_random": float(best.mean()),
    }


def score_models(paths: list[Path], data: dict) -> dict[str, dict]:
    """:func:`score` for the reward ensembles of finished runs, keyed by the run's cell path.

    :param paths: ``TeamPbrlSAC`` zips; a path that is no file is an error, before any load.
    """
    from sb3_teampref import TeamPbrlSAC

    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise SystemExit(f"--models: no such file: {missing}")
    scored = {}
    for path in paths:
        model = TeamPbrlSAC.load(path, device="cpu")
        if model.team_env_id != ENV_ID:
            raise SystemExit(f"--models: {path} was trained on {model.team_env_id}; the probe's data are {ENV_ID}'s")
        name = "/".join(path.parent.parts[-5:])
        scored[name] = {"model": str(path), **score(model.reward_model, data, model.segment_length, 0)}
        scored[name]["crash_state"] = crash_state_actions(model, data)
        means = scored[name]["class_means"]
        print(
            f"{name}: Spearman {scored[name]['spearman']:.2f}, Pearson {scored[name]['pearson']:.2f}, "
            f"pref acc {scored[name]['preference_accuracy']:.2f}, scale ratio {scored[name]['scale_ratio']:.3f}, "
            f"action spread {scored[name]['action_spread']:.3f}, driving class R2 {scored[name]['driving_class_r2']:.2f}; "
            f"order low->high {sorted(means, key=means.get)}; crash state {scored[name]['crash_state']}",
            flush=True,
        )
    return scored


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results["candidates"])
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.5))
    x = np.arange(len(names))
    for offset, key in ((-0.2, "spearman"), (0.0, "pearson"), (0.2, "preference_accuracy")):
        left.bar(x + offset, [results["candidates"][n][key] for n in names], 0.2, label=key)
    left.axhline(0.8, color="k", lw=0.8, ls="--")
    left.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    left.set_ylim(0, 1)
    left.legend(fontsize=8)
    left.set_title("held-out scores (target: Spearman >= 0.8)")
    classes = sorted({c for n in names for c in results["candidates"][n]["class_means"]}, key=float)
    for n in names:
        means = results["candidates"][n]["class_means"]
        right.plot([float(c) for c in classes if c in means], [means[c] for c in classes if c in means], "o-", label=n)
    right.set_xlabel("true reward class (Table 5; -1 includes the crash state)")
    right.set_ylabel("learned reward, mean")
    right.legend(fontsize=7)
    right.set_title("learned reward per class: a ranking is increasing")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=list(CANDIDATES))
    parser.add_argument("--episodes", type=int, default=40, help="training episodes per data level")
    parser.add_argument("--held-out-episodes", type=int, default=10, help="held-out episodes per level")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="fit seeds (labels, sampler, init)")
    parser.add_argument("--cache", type=Path, default=Path("runs") / "highway_reward_probe")
    parser.add_argument("--out", type=Path, default=RESULTS / "highway_reward_probe")
    parser.add_argument(
        "--models", type=Path, nargs="+", help="score these runs' reward models (TeamPbrlSAC zips) instead of fitting"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.held_out_episodes < 1:
        parser.error(f"--episodes and --held-out-episodes must be >= 1, got {args.episodes} and {args.held_out_episodes}")
    import torch as th

    th.set_num_threads(1)
    t0 = time.perf_counter()
    data = load_data(ENV_ID, args.episodes, args.held_out_episodes, args.cache)
    shares = {eps: float(np.mean(d["rewards"] == -1)) for eps, d in data["train"].items()}
    print(f"data in {time.perf_counter() - t0:.0f} s; share of steps at -1 per level (random AI share): {shares}", flush=True)
    results = {"env": ENV_ID, "levels": LEVELS, "share_at_minus_one": shares, "seeds": args.seeds, "candidates": {}}
    if args.models:
        results["candidates"] = score_models(args.models, data)
        args.candidates = []
    for name in args.candidates:
        candidate = CANDIDATES[name]
        runs = []
        for seed in args.seeds:
            t1 = time.perf_counter()
            model, stats = fit(candidate, data, seed)
            runs.append({**stats, **score(model, data, candidate.segment_length, seed), "seconds": time.perf_counter() - t1})
        mean = {
            k: float(np.mean([r[k] for r in runs]))
            for k in (
                "spearman",
                "pearson",
                "preference_accuracy",
                "tie_share",
                "crashed_tie_share",
                "scale_ratio",
                "action_spread",
                "driving_within_std",
                "driving_class_r2",
            )
        }
        classes = {
            c: float(np.mean([r["class_means"][c] for r in runs if c in r["class_means"]])) for c in runs[0]["class_means"]
        }
        results["candidates"][name] = {
            "candidate": asdict(candidate),
            **mean,
            "class_means": classes,
            "goal_ranks_first": all(r["goal_ranks_first"] for r in runs),
            "runs": runs,
        }
        order = sorted(classes, key=classes.get)
        print(
            f"{name}: ties {mean['tie_share']:.2f} (crashed {mean['crashed_tie_share']:.2f}); Spearman {mean['spearman']:.2f}, "
            f"Pearson {mean['pearson']:.2f}, pref acc {mean['preference_accuracy']:.2f}, action spread "
            f"{mean['action_spread']:.3f}, driving class R2 {mean['driving_class_r2']:.2f}; order low->high {order}",
            flush=True,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(results, indent=1))
    plot(results, args.out.with_suffix(".png"))
    print(f"wrote {args.out.with_suffix('.json')} and .png in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
