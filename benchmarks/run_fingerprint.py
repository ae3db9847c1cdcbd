"""Fingerprint of a short training run: does a change leave results exactly as they were?

Trains :class:`~sb3_teampref.TeamPbrlSAC` (PEBBLE, the scripted oracle teacher, seed 0, one
torch thread) for 2 200 steps on MAHalfCheetah-v0 and on MAHighwayRight-v0, with a small
schedule that gives exactly 4 feedback sessions: 200 random seed steps, 200 steps of
state-entropy pre-training, then 4 queries every 500 steps (steps 400, 900, 1 400 and 1 900)
until the 16 labels are spent. It writes the SHA-256 of

* ``policy``: the SAC policy's parameters and buffers (``model.policy.state_dict()``);
* ``reward_model``: the reward ensemble's (``model.reward_model.state_dict()``);
* ``preferences``: the queried segments and their labels (``model.preferences``: observations,
  joint actions, true rewards, labels and session of every query, in the order asked).

Each tensor is hashed as its name, dtype and shape, then its bytes, C-contiguous and
little-endian, in sorted name order, so a digest depends on the numbers only. Run it at the
commit before a refactor and at its last commit on the same machine: a refactor that changes
no result leaves all six digests equal (issue 38).

Usage::

    python benchmarks/run_fingerprint.py --name fingerprint_before
    python benchmarks/run_fingerprint.py --compare benchmarks/results/fingerprint_before.json

Writes ``benchmarks/results/<name>.json`` and ``.png``; with ``--compare`` it exits with status
1 when a digest differs from that file's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

RESULTS = Path(__file__).parent / "results"
ENVS = ("MAHalfCheetah-v0", "MAHighwayRight-v0")
#: The schedule: sessions at steps 400, 900, 1 400 and 1 900; the label budget ends them.
SCHEDULE: dict[str, int] = {
    "learning_starts": 200,
    "unsupervised_steps": 200,
    "feedback_freq": 500,
    "queries_per_session": 4,
    "max_labels": 16,
    "reward_epochs": 10,
}
STEPS = 2200
SESSIONS = 4
DIGESTS = ("policy", "reward_model", "preferences")

__all__ = ["DIGESTS", "ENVS", "SCHEDULE", "fingerprint", "hash_arrays", "main"]


def hash_arrays(arrays: dict[str, Any]) -> str:
    """The SHA-256 of named arrays or tensors, independent of their order in ``arrays``.

    :param arrays: name -> numpy array or torch tensor.
    :return: the hex digest of each array's name, dtype, shape and little-endian bytes, in
        sorted name order.
    """
    digest = hashlib.sha256()
    for name in sorted(arrays):
        value = arrays[name]
        if hasattr(value, "detach"):  # a torch tensor
            value = value.detach().cpu().numpy()
        array = np.ascontiguousarray(value)
        array = array.astype(array.dtype.newbyteorder("<"), copy=False)
        digest.update(f"{name}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def fingerprint(env_id: str, steps: int = STEPS) -> dict[str, Any]:
    """Train one short run and hash what it learned.

    :param env_id: the team env.
    :param steps: training steps.
    :return: the digests (:data:`DIGESTS`), the sessions and labels, and the wall seconds.
    """
    import torch as th

    from sb3_teampref.zoo.run_builder import build_run

    th.set_num_threads(1)
    start = time.perf_counter()
    # The run builder with no profile: TeamPbrlSAC's defaults under SCHEDULE.
    model = build_run(env_id, None, "pebble", 0, profile=None, overrides=SCHEDULE, device="cpu", verbose=0)
    model.learn(steps)
    seconds = time.perf_counter() - start
    prefs = model.preferences
    result = {
        "policy": hash_arrays(model.policy.state_dict()),
        "reward_model": hash_arrays(model.reward_model.state_dict()),
        "preferences": hash_arrays(
            {
                "observations": prefs.observations,
                "joint_actions": prefs.joint_actions,
                "true_rewards": prefs.true_rewards,
                "labels": prefs.labels,
                "session": prefs.session,
            }
        ),
        "sessions": int(model.schedule.sessions),
        "labels": int(prefs.n_labelled),
        "seconds": seconds,
    }
    model.get_env().close()
    if result["sessions"] != SESSIONS:
        raise RuntimeError(f"{env_id}: {result['sessions']} feedback sessions in {steps} steps, expected {SESSIONS}")
    return result


def _git_commit() -> str | None:
    """The checkout's commit (with ``+dirty`` when the package has uncommitted changes), if any."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "sb3_teampref"], cwd=root, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return commit + ("+dirty" if dirty.strip() else "")


def _plot(runs: dict[str, dict[str, Any]], path: Path) -> None:
    """A text figure: each env's digests (first 16 hex digits), sessions, labels and seconds."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    lines = []
    for env_id, run in runs.items():
        lines.append(f"{env_id}: {run['sessions']} sessions, {run['labels']} labels, {run['seconds']:.0f} s")
        lines += [f"    {key:<13}{run[key][:16]}" for key in DIGESTS]
    fig, ax = plt.subplots(figsize=(6.5, 0.32 * len(lines) + 0.8))
    ax.axis("off")
    ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=9, va="top", transform=ax.transAxes)
    ax.set_title(f"Training fingerprint, {STEPS} steps, seed 0 (SHA-256, first 16 hex digits)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--steps", type=int, default=STEPS)
    parser.add_argument("--name", default="fingerprint", help="results/<name>.json and .png")
    parser.add_argument("--compare", type=Path, help="a previous run's JSON: exit 1 if a digest differs")
    args = parser.parse_args()

    import torch as th

    commit = _git_commit()  # before training: the code that trains
    runs = {}
    for env_id in args.envs:
        runs[env_id] = fingerprint(env_id, args.steps)
        print(json.dumps({"env": env_id, **runs[env_id]}), flush=True)
    record = {
        "steps": args.steps,
        "schedule": SCHEDULE,
        "seed": 0,
        "torch_threads": 1,
        "git_commit": commit,
        "torch": th.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "runs": runs,
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    _plot(runs, RESULTS / f"{args.name}.png")
    if args.compare is not None:
        previous = json.loads(args.compare.read_text())["runs"]
        differ = [
            f"{env_id} {key}: {previous[env_id][key]} -> {run[key]}"
            for env_id, run in runs.items()
            if env_id in previous
            for key in DIGESTS
            if previous[env_id][key] != run[key]
        ]
        print("\n".join(differ) if differ else f"all digests equal those of {args.compare}")
        if differ:
            sys.exit(1)


if __name__ == "__main__":
    main()
