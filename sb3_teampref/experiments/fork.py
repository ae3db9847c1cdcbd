"""Forking at the access budget: one training of the prefix that a seed's conditions share.

In one training seed the conditions ``specified``, ``partial_access`` and ``partial_access_bc``
are the same run up to the access-budget step ``B = round(H_B * n_timesteps)``, to the last
digit: before ``B`` the real human acts in all three, the behaviour-cloned human model draws
from random streams of its own, and nothing else differs. So the grid trains that prefix once
per (env, method, seed): when the ``specified`` cell reaches ``B`` (the start of the rollout
that holds step ``B + 1``), it writes a *fork snapshot* of its whole training state into
``OUT/_forks/<env>/<method>/seed_<s>/step_<B>/``, and a partial cell that finds one starts
from it instead of from step 0.

A snapshot is exact, not a checkpoint (which restarts the random streams and the env's
episodes): it holds

* the model (``model.zip``: weights, optimisers, reward model, labels, feedback schedule,
  query / teacher random streams, SB3's ``_last_obs``, ``_episode_num``, ``ep_info_buffer``,
  ``_n_updates``, ...) and the replay buffer;
* the training VecEnv, pickled whole (``env.pkl``): the Monitor's and TimeLimit's episode
  counters, the TeamEnv and its human policies, every ``np_random`` (env, action spaces); a
  MuJoCo env's ``MjData`` is copied in full (``mj_copyData``: positions, velocities, warm
  start and the derived quantities), so a fork mid-episode goes on bit for bit;
* the global random streams (``random``, NumPy, PyTorch) and the model's action space's, and,
  before the first feedback session, the state-entropy reward's running statistics
  (``rng.pkl``), restored right before the first step after the fork;
* the cell callback's state (evaluations so far, the training returns since the last one) and
  the steps of the feedback sessions that trained the reward model (``meta.json``).

The partial cell then sets its own condition's human side on the restored env and model
(``access_budget``, ``human_after_budget``); with ``human_after_budget="bc"`` it builds its human
model as its own run would have (from the seed) and replays its fits: one on the buffer's first
``t`` pairs for each session step ``t < B``, and the last one on the first ``B`` pairs, as the
unforked run fits them. A test (``tests/test_fork.py``) checks on MAHalfCheetah-v0 and
MAHighwayRight-v0 that forked and unforked cells give the same evaluations and labels, to the
last digit.

A snapshot is written only by a ``specified`` cell that ran uninterrupted from step 0 to ``B``
(a resumed cell is not bit-identical to an uninterrupted one) and whose rollouts are counted in
steps. A partial cell forks only from a snapshot whose settings (steps, evaluations, profile,
hyperparameters, package commit) are its own; otherwise, or when no snapshot comes, it trains
the prefix itself, as before. Spec option ``fork: false`` turns forking off.
"""

from __future__ import annotations

import json
import pickle
import random
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.experiments.spec import Cell, ExperimentSpec, condition_env_kwargs

__all__ = [
    "FORK_DIR",
    "capture_env",
    "fork_step",
    "fork_steps_of_source",
    "load_fork",
    "no_snapshot",
    "restore_env",
    "snapshot_folder",
    "wait_for_snapshot",
    "write_snapshot",
]

#: The folder of the fork snapshots under a grid's output folder.
FORK_DIR = "_forks"
_SOURCE_CONDITION = "specified"
_MUJOCO_ATTRS = ("model", "data", "mujoco_renderer")
#: A partial cell waits for its snapshot while its ``specified`` cell runs and makes progress.
_WAIT_POLL_S = 5.0
_WAIT_STALL_S = 900.0
#: ... and for a specified cell that is not running yet, as long as a cell takes to start.
_WAIT_START_S = 30.0


def _human_side(spec: ExperimentSpec, cell: Cell) -> dict[str, Any]:
    return condition_env_kwargs(spec.conditions[cell.condition], cell.env_id)


def fork_step(spec: ExperimentSpec, cell: Cell) -> int | None:
    """The step a partial cell forks at (its budget step ``B``), or ``None`` if it does not fork.

    A cell forks when the spec has ``fork`` on and a ``specified`` condition, and its own
    condition differs from ``specified`` only in the access budget (``0 < H_B < 1``) and who
    acts after it.
    """
    if not spec.fork or cell.is_reference or cell.condition == _SOURCE_CONDITION or _SOURCE_CONDITION not in spec.conditions:
        return None
    source = _human_side(spec, Cell(cell.env_id, _SOURCE_CONDITION, cell.method, cell.seed))
    own = _human_side(spec, cell)
    if float(source.get("access_budget", 1.0)) != 1.0 or source.get("human_after_budget", "random") != "random":
        return None
    if own.get("human_policies") != source.get("human_policies"):
        return None
    budget = float(own.get("access_budget", 1.0))
    if not 0.0 < budget < 1.0:
        return None
    step = round(budget * spec.n_timesteps[cell.env_id])
    return step if step > 0 else None


def fork_steps_of_source(spec: ExperimentSpec, cell: Cell) -> list[int]:
    """The budget steps at which a ``specified`` cell writes snapshots (empty for other cells)."""
    if cell.is_reference or cell.condition != _SOURCE_CONDITION:
        return []
    steps = {fork_step(spec, Cell(cell.env_id, c, cell.method, cell.seed)) for c in spec.conditions}
    return sorted(s for s in steps if s is not None)


def snapshot_folder(out: str | Path, cell: Cell, step: int) -> Path:
    """``OUT/_forks/<env>/<method>/seed_<s>/step_<B>``: the snapshot a cell's seed forks from."""
    return Path(out) / FORK_DIR / cell.env_id / cell.method / f"seed_{cell.seed}" / f"step_{step}"


# ---------------------------------------------------------------------- the env's state
def capture_env(vec_env: Any) -> bytes:
    """The whole state of a DummyVecEnv, pickled (MuJoCo's ``MjData`` copied in full).

    Gymnasium's MuJoCo envs pickle as their constructor arguments (``EzPickle``), so their
    simulation state and ``np_random`` would come back fresh: they travel beside the env.
    """
    import cloudpickle

    extras = []
    for env in vec_env.envs:
        base = env.unwrapped
        if hasattr(base, "data") and hasattr(base, "model") and type(base.data).__module__.startswith("mujoco"):
            extras.append({"dict": {k: v for k, v in vars(base).items() if k not in _MUJOCO_ATTRS}, "data": base.data})
        else:
            extras.append(None)
    return cloudpickle.dumps((vec_env, extras))


def restore_env(blob: bytes) -> Any:
    """The VecEnv of :func:`capture_env`, in the state it was captured in."""
    import mujoco

    vec_env, extras = pickle.loads(blob)
    for env, extra in zip(vec_env.envs, extras, strict=True):
        if extra is not None:
            base = env.unwrapped
            vars(base).update(extra["dict"])
            mujoco.mj_copyData(base.data, base.model, extra["data"])
    return vec_env


def _team_env(env: Any) -> Any:
    from sb3_teampref.envs.team_env import TeamEnv

    while not isinstance(env, TeamEnv):
        env = env.env
    return env


def _set_human_side(vec_env: Any, kwargs: dict[str, Any]) -> None:
    """Give the restored env the partial cell's own condition (its gym.make kwargs)."""
    import dataclasses

    from sb3_teampref.envs.team_env import check_access_budget, check_human_after_budget

    budget, after = float(kwargs.get("access_budget", 1.0)), kwargs.get("human_after_budget", "random")
    check_access_budget(budget)
    check_human_after_budget(after, budget)
    for env in vec_env.envs:
        team = _team_env(env)
        team.access_budget, team.human_after_budget, team.human_model = budget, after, None
        base = env.unwrapped
        if getattr(base, "spec", None) is not None:
            base.spec = dataclasses.replace(base.spec, kwargs={**base.spec.kwargs, **kwargs})


# ---------------------------------------------------------------------- writing
def _rng_state(model: Any) -> dict[str, Any]:
    import torch as th

    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
        "action_space": model.action_space.np_random.bit_generator.state,
    }
    source = getattr(model.replay_buffer, "reward_source", None)
    entropy = getattr(source, "state_entropy", None) if source is not None and source.phase == "state_entropy" else None
    if entropy is not None:
        state["state_entropy_stats"] = dict(vars(entropy.stats))
    return state


def set_rng_state(model: Any, state: dict[str, Any]) -> None:
    """Restore :func:`_rng_state` (right before the first step after the fork)."""
    import torch as th

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    th.set_rng_state(state["torch"])
    model.action_space.np_random.bit_generator.state = state["action_space"]
    if "state_entropy_stats" in state:
        vars(model.replay_buffer.reward_source.state_entropy.stats).update(state["state_entropy_stats"])


def write_snapshot(model: Any, folder: Path, cell_state: dict[str, Any], meta: dict[str, Any]) -> None:
    """Write a fork snapshot atomically (staging folder + rename, as a checkpoint is written)."""
    if (folder / "meta.json").exists():
        return  # an earlier run of the source cell wrote it: it is the same state
    staging = folder.with_name(folder.name + ".new")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    model.save(staging / "model.zip")
    model.save_replay_buffer(staging / "replay_buffer.pkl")
    (staging / "env.pkl").write_bytes(capture_env(model.get_env()))
    with open(staging / "rng.pkl", "wb") as f:
        pickle.dump(_rng_state(model), f)
    atomic_write_text(staging / "state.json", json.dumps(cell_state))
    atomic_write_text(staging / "meta.json", json.dumps(meta, indent=1, default=repr))  # last: a whole snapshot
    shutil.rmtree(folder, ignore_errors=True)
    staging.rename(folder)


def no_snapshot(folder: Path) -> None:
    """Say that no snapshot will come to ``folder`` (its source cell resumed before it)."""
    if not (folder / "meta.json").exists():
        folder.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder.with_name(folder.name + ".none"), f"{time.ctime()}\n")


# ---------------------------------------------------------------------- reading
def _comparable(settings: dict[str, Any]) -> dict[str, Any]:
    """The settings a snapshot and its fork share: all but the human side."""
    hyperparams = {k: v for k, v in settings["hyperparams"].items() if k != "human_model_kwargs"}
    return {**{k: v for k, v in settings.items() if k != "env_kwargs"}, "hyperparams": hyperparams}


def usable_snapshot(folder: Path, settings: dict[str, Any], git_commit: str | None) -> dict[str, Any] | None:
    """The snapshot's ``meta.json`` if a cell with ``settings`` may fork from it, else ``None``."""
    from sb3_teampref.experiments.cell import read_json

    meta = read_json(folder / "meta.json")
    if meta is None or _comparable(meta["settings"]) != _comparable(settings):
        return None
    if meta.get("git_commit") != git_commit:
        return None
    return meta


def wait_for_snapshot(spec: ExperimentSpec, cell: Cell, out: Path, step: int, settings: dict[str, Any], git_commit: str | None):
    """The usable snapshot of ``cell``'s seed, waiting while its ``specified`` cell runs toward it.

    Never blocks for good: it stops waiting once the ``specified`` cell has not started within a
    half a minute, has finished, resumed (``step_<B>.none``), passed the step, or not moved for a
    quarter of an hour; then ``None`` (train unforked).
    """
    from sb3_teampref.experiments.cell import CELL_FILES, cell_is_locked, read_json

    folder = snapshot_folder(out, cell, step)
    source = out / Cell(cell.env_id, _SOURCE_CONDITION, cell.method, cell.seed).key
    started = last_move = time.monotonic()
    last_step = -1
    while True:
        meta = usable_snapshot(folder, settings, git_commit)
        if meta is not None:
            return folder, meta
        if (folder / "meta.json").exists() or folder.with_name(folder.name + ".none").exists():
            return None  # an unusable snapshot, or none will come
        if (source / CELL_FILES["result"]).exists():
            return None
        if not cell_is_locked(source):
            if time.monotonic() - started > _WAIT_START_S:
                return None  # the specified cell is not running
            time.sleep(_WAIT_POLL_S)  # it may be starting beside this cell
            continue
        progress = (read_json(source / CELL_FILES["progress"]) or {}).get("timestep", 0)
        if progress > step:
            time.sleep(_WAIT_POLL_S)  # the snapshot may be being written; then it is there or never
            meta = usable_snapshot(folder, settings, git_commit)
            return (folder, meta) if meta is not None else None
        if progress != last_step:
            last_move, last_step = time.monotonic(), progress
        elif time.monotonic() - last_move > _WAIT_STALL_S:
            return None
        time.sleep(_WAIT_POLL_S)


def load_fork(spec: ExperimentSpec, cell: Cell, folder: Path, snapshot: Path, meta: dict[str, Any], hyperparams: dict[str, Any]):
    """The partial cell's model at the snapshot's step, with its own human side.

    :return: ``(model, cell_state, rng_state)``: the cell callback's state to go on from, and
        the random streams to restore right before the first step.
    """
    import torch as th

    from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC
    from sb3_teampref.experiments.cell import CELL_FILES, read_json

    kwargs = _human_side(spec, cell)
    env = restore_env((snapshot / "env.pkl").read_bytes())
    _set_human_side(env, kwargs)
    model = TeamPbrlSAC.load(snapshot / "model.zip", env=env, force_reset=False)
    model.load_replay_buffer(snapshot / "replay_buffer.pkl")
    model.access_budget = float(kwargs.get("access_budget", 1.0))
    model.human_after_budget = kwargs.get("human_after_budget", "random")
    model.human_model_kwargs = dict(hyperparams.get("human_model_kwargs") or {})
    model.preferences_path = str(folder / CELL_FILES["labels"])
    if model.human_after_budget == "bc":
        _replay_human_model(model, meta, fork_step(spec, cell))
    if len(model.preferences):
        model.preferences.save(model.preferences_path)  # the labels of the sessions before the fork
    with open(snapshot / "rng.pkl", "rb") as f:
        rng = pickle.load(f)
    state = read_json(snapshot / "state.json")
    th.set_num_threads(1)
    return model, state, rng


def _replay_human_model(model: Any, meta: dict[str, Any], budget_step: int) -> None:
    """Build and fit the behaviour-cloned human as the unforked run would have by the snapshot.

    That run fits it in every session that trained the reward model while access lasts (steps
    ``t < B``), on the buffer's first ``t`` pairs, and a last time at step ``B`` on the first
    ``B``: the buffer of the snapshot holds them all, in order.
    """
    model.build_human_model()
    step = int(meta["step"])
    obs, actions, time_index = model.replay_buffer.oracle_human_pairs()
    fits = [t for t in meta["fit_steps"] if t < budget_step and t <= step]
    if step >= budget_step:
        fits.append(budget_step)
    for t in fits:
        keep = time_index < t
        model.last_human_model_fit = model.human_model.fit(obs[keep], actions[keep], time_index[keep])
