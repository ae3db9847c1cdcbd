"""One cell of an experiment grid: a training that evaluates, checkpoints and resumes itself.

:func:`run_cell` trains one env x condition x method x seed with one torch thread:

* TeamPbrlSAC with the profile's entry for the env, the spec's ``params``, the cell's method
  and the condition's human side; or, for the ``sac`` reference, SB3 SAC on the true team
  reward with the default human and full access (the profile's SAC values only), and for
  ``fastsac`` the package's FastSAC the same way;
* every ``eval_freq`` steps, the true team return with the real human and full access (and the
  success rate where the env reports ``is_success``), over the same ``eval_episodes`` start
  states at every evaluation of a cell: the evaluation env is reseeded with
  ``EVAL_SEED_OFFSET + seed`` before each one, so evaluations are reproducible, survive a
  resume, and differ between a cell's training seeds
  (:func:`~sb3_teampref.experiments.team_evaluation.evaluate_team`);
* with each evaluation, the mean true team return of the training episodes that ended since the
  previous one (``training_return_mean``, ``training_episodes``): the team as it trains, with
  the human who acted (random actions once a partial access budget is spent), which is what a
  learning curve of training episodes shows;
* a checkpoint after every evaluation and every feedback session: the model (with its reward
  model, labels and schedule), the replay buffer (with human actions and true rewards) and the
  evaluations so far, written to a staging folder and swapped in, so a run killed at any
  moment keeps its last whole checkpoint; the labels are also written atomically to
  ``labels.npz`` after every session;
* forking (the spec's ``fork``, on by default; :mod:`sb3_teampref.experiments.fork`): a
  ``specified`` cell that reaches the budget step ``B`` of a partial-access cell of its seed
  writes an exact *fork snapshot* (model, buffer, the env pickled whole, every random stream)
  to ``OUT/_forks/``; the partial cell, finding none of its own checkpoint, starts from that
  snapshot with its own condition's human side instead of training the shared prefix, and
  records it (``fork`` in ``config.json``, ``result.json`` and its checkpoints). Its
  evaluations and labels equal an unforked cell's to the last digit; without a usable
  snapshot it trains from step 0. After the fork its checkpoints are normal ones.

The cell's folder holds ``config.json`` (the resolved hyperparameters, seed and :func:`provenance`:
package versions, git commit, CPU), ``evaluations.json``, ``progress.json``, ``checkpoint/``, ``labels.npz``,
``model.zip``, ``policy.zip`` (the final policy alone) and ``result.json`` once finished, or ``error.txt`` with the traceback of a
failure; ``reevaluations.json`` once its policy is evaluated again
(:mod:`sb3_teampref.experiments.evaluate`). A finished cell never runs again; an unfinished one resumes from its checkpoint
(:func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`, a reference cell's too, then
``learn(..., reset_num_timesteps=False)``; the random streams restart, so a resumed cell is not
bit-identical to an uninterrupted one: its ``result.json`` lists the steps it resumed at, ``resumed_at``).
"""

from __future__ import annotations

import fcntl
import json
import os
import platform
import shutil
import socket
import subprocess
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.algorithms.checkpoint import load_checkpoint
from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.envs.registry import make_env
from sb3_teampref.experiments.spec import Cell, ExperimentSpec, ExperimentSpecError
from sb3_teampref.zoo.config import ZooConfigError
from sb3_teampref.zoo.run_builder import build_run, evaluate_zoo_strings, profile_entry, reference_class, run_hyperparams

__all__ = [
    "CELL_FILES",
    "EVAL_SEED_OFFSET",
    "cell_hyperparams",
    "cell_is_locked",
    "cell_settings",
    "evaluate_zoo_strings",
    "provenance",
    "read_json",
    "restore_checkpoint",
    "run_cell",
    "save_checkpoint",
    "settings_mismatch",
]

#: What a cell's folder holds.
CELL_FILES = {
    "config": "config.json",
    "evaluations": "evaluations.json",
    "progress": "progress.json",
    "result": "result.json",
    "error": "error.txt",
    "checkpoint": "checkpoint",
    "labels": "labels.npz",
    "model": "model.zip",
    "policy": "policy.zip",
    "reevaluations": "reevaluations.json",
    "lock": "lock",
}
_PROGRESS_EVERY = 1000
#: A cell of training seed ``s`` evaluates from reset seed ``EVAL_SEED_OFFSET + s`` (its episodes
#: then follow from that seed), away from the seeds that training resets use.
EVAL_SEED_OFFSET = 1_000_000


def read_json(path: Path) -> Any:
    """A JSON file's content, or ``None`` when it is missing or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _entry(spec: ExperimentSpec, cell: Cell) -> dict[str, Any]:
    """The profile's entry for the cell's env with the spec's ``params`` on top."""
    return profile_entry(cell.env_id, spec.profile, spec.params)


def cell_hyperparams(spec: ExperimentSpec, cell: Cell) -> dict[str, Any]:
    """The constructor arguments of a cell, as JSON-able values (RL Zoo strings unevaluated).

    The run builder's order (:func:`~sb3_teampref.zoo.run_builder.run_hyperparams`): profile
    entry < the cell's method (and, on MA Highway, its segment length from Tables 7-8) < spec
    ``params``, the cell's method always winning. A reference cell keeps only its learner's
    arguments (SAC's; FastSAC's ``manual_backward`` too). ``buffer_size`` defaults to the cell's
    steps: the buffer never wraps, as with SB3's 1M default, and a checkpoint holds no empty
    rows. ``human_model_kwargs`` (the cloned human's
    :class:`~sb3_teampref.humans.human_model.HumanModel` arguments) apply only to the cells
    whose condition has ``human_after_budget: bc``; the other cells have no cloned human.
    """
    try:
        hyperparams = run_hyperparams(
            cell.env_id, cell.method, spec.profile, spec.params, spec.n_timesteps[cell.env_id], where=cell.key
        )
    except ZooConfigError as error:
        raise ExperimentSpecError(str(error)) from None
    if spec.env_kwargs(cell).get("human_after_budget") != "bc":
        hyperparams.pop("human_model_kwargs", None)
    return hyperparams


def cell_settings(spec: ExperimentSpec, cell: Cell) -> dict[str, Any]:
    """What a cell trains and evaluates with, as ``config.json`` records it (JSON values).

    Two specs that give one ``--out`` share a cell only where these agree: the cell's steps,
    evaluation schedule, profile, env arguments (its condition) and hyperparameters.
    """
    settings = {
        "n_timesteps": spec.n_timesteps[cell.env_id],
        "eval_freq": spec.eval_freq,
        "eval_episodes": spec.eval_episodes,
        "profile": spec.profile,
        "env_kwargs": spec.env_kwargs(cell),
        "hyperparams": cell_hyperparams(spec, cell),
    }
    return json.loads(json.dumps(settings, default=repr))


def settings_mismatch(spec: ExperimentSpec, cell: Cell, out: str | Path) -> str | None:
    """Why the cell already in ``out`` was not made with ``spec``'s settings, or ``None``.

    ``None`` also when ``out`` holds no ``config.json`` for the cell yet.
    """
    recorded = read_json(Path(out) / cell.key / CELL_FILES["config"])
    if recorded is None:
        return None
    wanted = cell_settings(spec, cell)
    differ = [f"{k}: {recorded.get(k)!r} there, {v!r} in {spec.name!r}" for k, v in wanted.items() if recorded.get(k) != v]
    if not differ:
        return None
    return f"{cell.key} in {out} was made by spec {recorded.get('spec')!r} with other settings ({'; '.join(differ)})"


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    versions = {"python": platform.python_version()}
    for name in ("sb3_teampref", "stable_baselines3", "torch", "gymnasium", "mujoco", "highway_env", "numpy"):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            pass
    return versions


def provenance() -> dict[str, Any]:
    """Where a number was measured: package versions, git commit and machine.

    The machine matters: torch picks its CPU kernels (``cpu_capability``: AVX2, AVX-512) by CPU,
    and chaotic rollouts (MuJoCo) carry the last-bit differences into the returns, so the same
    code and seed give other numbers on another CPU.
    """
    import torch as th

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {
        "versions": _versions(),
        "git_commit": _git_commit(),
        "host": socket.gethostname(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "cpu_capability": th.backends.cpu.get_cpu_capability(),
    }


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        )
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def save_checkpoint(model: Any, folder: Path, state: dict[str, Any]) -> None:
    """Save model, replay buffer and ``state`` to ``folder`` atomically (staging folder + swap).

    A process killed at any moment leaves either the previous or the new checkpoint whole;
    :func:`restore_checkpoint` finds it.
    """
    staging, previous = folder.with_name(folder.name + ".new"), folder.with_name(folder.name + ".old")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    model.save(staging / "model.zip")
    model.save_replay_buffer(staging / "replay_buffer.pkl")
    atomic_write_text(staging / "state.json", json.dumps(state))
    shutil.rmtree(previous, ignore_errors=True)
    if folder.exists():
        folder.rename(previous)
    staging.rename(folder)
    shutil.rmtree(previous, ignore_errors=True)


def restore_checkpoint(folder: Path) -> dict[str, Any] | None:
    """The state of the last whole checkpoint in ``folder`` (``None`` if there is none).

    Repairs a swap that a kill interrupted between its two renames.
    """
    previous = folder.with_name(folder.name + ".old")
    if not (folder / "state.json").exists() and (previous / "state.json").exists():
        shutil.rmtree(folder, ignore_errors=True)
        previous.rename(folder)
    shutil.rmtree(folder.with_name(folder.name + ".new"), ignore_errors=True)
    return read_json(folder / "state.json")


class _Lock:
    """An exclusive ``flock`` on the cell's lock file: a cell runs in one process at a time.

    The kernel releases it when the process dies, ``kill -9`` included.
    """

    def __init__(self, path: Path):
        self.file = open(path, "a")  # held for the whole run
        try:
            fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.close()
            raise

    def release(self) -> None:
        fcntl.flock(self.file, fcntl.LOCK_UN)
        self.file.close()


def cell_is_locked(folder: Path) -> bool:
    """Whether a process is running this cell now."""
    path = folder / CELL_FILES["lock"]
    if not path.exists():
        return False
    try:
        _Lock(path).release()
    except BlockingIOError:
        return True
    return False


def _make_callback(
    cell: Cell,
    folder: Path,
    n_timesteps: int,
    eval_freq: int,
    eval_episodes: int,
    make_eval_env: Callable[[], Any],
    state: dict[str, Any] | None,
    verbose: int,
    snapshot_steps: Sequence[int] = (),
    write_fork_snapshot: Callable[[Any, int, int, dict[str, Any]], None] | None = None,
    restore_rng: dict[str, Any] | None = None,
    fork: dict[str, Any] | None = None,
):
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_teampref.experiments.team_evaluation import evaluate_team

    class CellCallback(BaseCallback):
        """Evaluations, checkpoints and progress of one cell."""

        def __init__(self) -> None:
            super().__init__()
            self.evaluations: list[dict[str, Any]] = list(state["evaluations"]) if state else []
            self.train_before = state["train_seconds"] if state else 0.0
            self.wall_before = state["wall_seconds"] if state else 0.0
            self.start = time.perf_counter()
            self.untimed = 0.0  # evaluation and checkpoint seconds of this process
            # true returns (Monitor's) of the training episodes ended since the last evaluation
            self.training_returns: list[float] = list(state.get("training_returns", [])) if state else []
            self.sessions = None
            self.eval_env = None
            # Steps of the feedback sessions that trained the reward model (a fork replays the
            # behaviour-cloned human's fits at them), and the fork this cell started from.
            self.fit_steps: list[int] = list(state.get("fit_steps", [])) if state else []
            self.fork = fork
            self.resumed_at: list[int] = list(state.get("resumed_at", [])) if state else []
            # Fork snapshots are written only by a run that went uninterrupted from step 0.
            self.snapshot_steps = sorted(snapshot_steps) if state is None else []

        def train_seconds(self) -> float:
            return self.train_before + time.perf_counter() - self.start - self.untimed

        def wall_seconds(self) -> float:
            return self.wall_before + time.perf_counter() - self.start

        def _on_training_start(self) -> None:
            self.eval_env = DummyVecEnv([make_eval_env])
            self.sessions = getattr(self.model, "feedback_sessions", None)
            if restore_rng is not None:  # a fork: the random streams of its snapshot, right before the first step
                from sb3_teampref.experiments.fork import set_rng_state

                set_rng_state(self.model, restore_rng)

        def _on_training_end(self) -> None:
            if not self.evaluations or self.evaluations[-1]["timestep"] != self.num_timesteps:
                self.evaluate()
            self.eval_env.close()

        def evaluate(self) -> None:
            t0 = time.perf_counter()
            scores = evaluate_team(self.model, self.eval_env, eval_episodes, EVAL_SEED_OFFSET + cell.seed)
            mean, std = scores["return_mean"], scores["return_std"]
            preferences = getattr(self.model, "preferences", None)
            self.evaluations.append(
                {
                    "timestep": int(self.num_timesteps),
                    "return_mean": mean,
                    "return_std": std,
                    "success_rate": scores["success_rate"],
                    "labels": preferences.n_labelled if preferences is not None else None,
                    "training_return_mean": float(np.mean(self.training_returns)) if self.training_returns else None,
                    "training_episodes": len(self.training_returns),
                    "train_seconds": self.train_seconds(),
                    "wall_seconds": self.wall_seconds(),
                }
            )
            atomic_write_text(folder / CELL_FILES["evaluations"], json.dumps(self.evaluations, indent=1))
            if verbose:
                print(f"[{cell.key}] step {self.num_timesteps}: team return {mean:.1f} +/- {std:.1f}", flush=True)
            self.training_returns = []
            self.untimed += time.perf_counter() - t0
            self.checkpoint()

        def checkpoint(self) -> None:
            t0 = time.perf_counter()
            state = {
                "timestep": int(self.num_timesteps),
                "evaluations": self.evaluations,
                "training_returns": self.training_returns,
                "train_seconds": self.train_seconds(),
                "wall_seconds": self.wall_seconds(),
                "fit_steps": self.fit_steps,
                "fork": self.fork,
                "resumed_at": self.resumed_at,
            }
            save_checkpoint(self.model, folder / CELL_FILES["checkpoint"], state)
            self.untimed += time.perf_counter() - t0

        def _on_rollout_start(self) -> None:
            # A fork snapshot at the budget step B: the state after step t <= B, where the
            # rollout that starts now would step past B.
            if not self.snapshot_steps:
                return
            train_freq = self.model.train_freq
            if train_freq.unit.value != "step":
                self.snapshot_steps = []  # rollouts of whole episodes: no step to cut at
                return
            t = self.num_timesteps
            steps_per_rollout = train_freq.frequency * self.model.n_envs
            for step in [s for s in self.snapshot_steps if t <= s < t + steps_per_rollout]:
                t0 = time.perf_counter()
                state = {
                    "timestep": int(t),
                    "evaluations": self.evaluations,
                    "training_returns": self.training_returns,
                    "train_seconds": self.train_seconds(),
                    "wall_seconds": self.wall_seconds(),
                    "fit_steps": self.fit_steps,
                }
                try:
                    write_fork_snapshot(self.model, step, t, state)
                except Exception:  # a snapshot is a saving, never a reason to fail: the forks train from 0
                    print(f"[{cell.key}] no fork snapshot at step {t}:\n{traceback.format_exc()}", flush=True)
                self.snapshot_steps.remove(step)
                self.untimed += time.perf_counter() - t0
            self.snapshot_steps = [s for s in self.snapshot_steps if s >= t]

        def _on_step(self) -> bool:
            t = self.num_timesteps
            self.training_returns += [float(info["episode"]["r"]) for info in self.locals["infos"] if "episode" in info]
            if t % _PROGRESS_EVERY == 0:
                progress = {"timestep": t, "n_timesteps": n_timesteps, "updated": time.time()}
                atomic_write_text(folder / CELL_FILES["progress"], json.dumps(progress))
            if t % eval_freq == 0 and t < n_timesteps:
                self.evaluate()  # the last one waits for training's end: after the last update
            return True

        def _on_rollout_end(self) -> None:
            # Runs after the reward-model callback's: a new feedback session is saved at once.
            sessions = getattr(self.model, "feedback_sessions", None)
            if sessions != self.sessions:
                self.sessions = sessions
                if self.model.last_session_stats.get("timestep") == self.num_timesteps:
                    self.fit_steps.append(int(self.num_timesteps))
                self.checkpoint()

    return CellCallback()


def _reference_class(cell: Cell) -> type:
    """The learner of a reference cell (:data:`~sb3_teampref.experiments.spec.REFERENCES`)."""
    return reference_class(cell.method)


def _build_model(spec: ExperimentSpec, cell: Cell, hyperparams: dict[str, Any], folder: Path) -> Any:
    """The cell's new model, from the run builder (:func:`~sb3_teampref.zoo.run_builder.build_run`)."""
    labels = {} if cell.is_reference else {"preferences_path": str(folder / CELL_FILES["labels"])}
    return build_run(
        cell.env_id, spec.env_kwargs(cell), cell.method, cell.seed, spec.profile, spec.params, hyperparams=hyperparams, **labels
    )


def _load_model(cell: Cell, folder: Path) -> Any:
    """The cell's model from its checkpoint, ready to resume.

    Every cell resumes through :func:`~sb3_teampref.algorithms.checkpoint.load_checkpoint`, as
    ``sb3-teampref train -i`` does: the buffer's unfinished episodes end at the cut (the resumed
    env resets, so no queried segment spans it; a reference learner's updates are unchanged, the
    cut being a time-out). A PbRL cell also takes back the labels given after the checkpoint (a
    kill between a session and its checkpoint) from the cell's label file.
    """
    # ``model.zip`` with ``replay_buffer.pkl`` beside it (checkpoint_files' non-step naming)
    checkpoint = folder / CELL_FILES["checkpoint"] / "model.zip"
    if cell.is_reference:
        return load_checkpoint(checkpoint, env=make_env(cell.env_id), learner=_reference_class(cell))
    labels = folder / CELL_FILES["labels"]
    return load_checkpoint(checkpoint, preferences_path=labels, recover_from=labels)


def _fork_from_snapshot(
    spec: ExperimentSpec,
    cell: Cell,
    out: Path,
    folder: Path,
    hyperparams: dict[str, Any],
    settings: dict[str, Any],
    where: dict[str, Any],
    verbose: int,
) -> tuple[Any, dict[str, Any], dict[str, Any], dict[str, Any]] | None:
    """A partial cell's model forked from its seed's snapshot, or ``None`` (train from step 0).

    :return: ``(model, cell state, random streams, fork record)``.
    """
    from sb3_teampref.experiments.fork import fork_step, load_fork, wait_for_snapshot

    step = fork_step(spec, cell)
    if step is None:
        return None
    found = wait_for_snapshot(spec, cell, out, step, settings, where["git_commit"])
    if found is None:
        return None
    snapshot, meta = found
    if spec.env_kwargs(cell).get("human_after_budget") == "bc" and meta.get("buffer_wrapped"):
        return None  # the behaviour-cloning fits need every pair since step 0
    model, state, rng = load_fork(spec, cell, folder, snapshot, meta, hyperparams)
    fork = {
        "snapshot": str(snapshot.relative_to(out)),
        "source": meta["source"],
        "step": int(meta["step"]),
        "budget_step": int(meta["budget_step"]),
        "prefix_train_seconds": state["train_seconds"],
        "prefix_wall_seconds": state["wall_seconds"],
    }
    if verbose:
        print(f"[{cell.key}] forked from {fork['snapshot']} at step {fork['step']}", flush=True)
    return model, state, rng, fork


def run_cell(spec: ExperimentSpec, cell: Cell, out: str | Path, verbose: int = 0) -> str:
    """Train one cell to its end, resuming from its checkpoint; never raises for a failed run.

    :param spec: the checked grid.
    :param cell: the cell to run.
    :param out: the grid's output folder; the cell's is ``out / cell.key``.
    :param verbose: SB3's verbosity for the model.
    :return: ``"done"`` (also when it had finished before), ``"failed"`` (traceback in
        ``error.txt``) or ``"locked"`` (another process is running it).
    """
    folder = Path(out) / cell.key
    folder.mkdir(parents=True, exist_ok=True)
    if (folder / CELL_FILES["result"]).exists():
        return "done"
    try:
        lock = _Lock(folder / CELL_FILES["lock"])
    except BlockingIOError:
        return "locked"
    try:
        import torch as th

        th.set_num_threads(1)
        (folder / CELL_FILES["error"]).unlink(missing_ok=True)
        n_timesteps = spec.n_timesteps[cell.env_id]
        hyperparams = cell_hyperparams(spec, cell)
        settings = cell_settings(spec, cell)
        where = provenance()
        state = restore_checkpoint(folder / CELL_FILES["checkpoint"])
        restore_rng, fork = None, None
        if state is not None:
            model = _load_model(cell, folder)
            fork = state.get("fork")
            # The steps it resumed at, kept in its checkpoints and its result: a resumed cell is
            # not bit-identical to one never stopped (its env restarts from its seed).
            state["resumed_at"] = [*state.get("resumed_at", []), int(model.num_timesteps)]
            if verbose:
                print(f"[{cell.key}] resumed at step {model.num_timesteps}", flush=True)
        else:
            forked = _fork_from_snapshot(spec, cell, Path(out), folder, hyperparams, settings, where, verbose)
            if forked is not None:
                model, state, restore_rng, fork = forked
            else:
                model = _build_model(spec, cell, hyperparams, folder)
        config = {
            "spec": spec.name,
            "cell": {"env_id": cell.env_id, "condition": cell.condition, "method": cell.method, "seed": cell.seed},
            **settings,
            "torch_threads": 1,
            "fork": fork,
            **where,
        }
        atomic_write_text(folder / CELL_FILES["config"], json.dumps(config, indent=1, default=repr))
        model.verbose = verbose
        if cell.is_reference:

            def make_eval_env() -> Any:
                return make_env(cell.env_id)
        else:
            make_eval_env = model.make_eval_env
        from sb3_teampref.experiments.fork import fork_steps_of_source, no_snapshot, snapshot_folder, write_snapshot

        snapshot_steps = fork_steps_of_source(spec, cell) if spec.fork else []
        if state is not None:  # a resumed run is not the exact prefix: the forks must not wait for it
            for step in snapshot_steps:
                no_snapshot(snapshot_folder(out, cell, step))

        def write_fork_snapshot(model: Any, step: int, timestep: int, cell_state: dict[str, Any]) -> None:
            buffer = model.replay_buffer
            meta = {
                "source": cell.key,
                "step": int(timestep),
                "budget_step": int(step),
                "settings": settings,
                "fit_steps": cell_state["fit_steps"],
                "buffer_wrapped": bool(buffer.full),
                "git_commit": where["git_commit"],
                "provenance": where,
                "written": time.time(),
            }
            write_snapshot(model, snapshot_folder(out, cell, step), cell_state, meta)
            if verbose:
                print(f"[{cell.key}] fork snapshot at step {timestep} for budget step {step}", flush=True)

        callback = _make_callback(
            cell,
            folder,
            n_timesteps,
            spec.eval_freq,
            spec.eval_episodes,
            make_eval_env,
            state,
            verbose,
            snapshot_steps=snapshot_steps,
            write_fork_snapshot=write_fork_snapshot,
            restore_rng=restore_rng,
            fork=fork,
        )
        remaining = n_timesteps - model.num_timesteps
        if remaining > 0:
            model.learn(remaining, callback=callback, reset_num_timesteps=state is None, log_interval=None)
        model.save(folder / CELL_FILES["model"])
        # The final policy alone (SB3's policy file, which the policy class's ``load`` opens: no
        # buffer, no labels), kept with the cell's results so anyone can re-evaluate it.
        model.policy.save(folder / CELL_FILES["policy"])
        result = {
            "timestep": int(model.num_timesteps),
            "final": callback.evaluations[-1] if callback.evaluations else None,
            "train_seconds": callback.train_seconds(),
            "wall_seconds": callback.wall_seconds(),
            "steps_per_second": n_timesteps / max(callback.train_seconds(), 1e-9),
        }
        if fork is not None:
            result["fork"] = fork
        if callback.resumed_at:
            result["resumed_at"] = callback.resumed_at
        if not cell.is_reference:
            result.update(
                labels=model.preferences.n_labelled,
                feedback_sessions=model.feedback_sessions,
                feedback_seconds=model.feedback_seconds,
                last_session=model.last_session_stats,
            )
        atomic_write_text(folder / CELL_FILES["result"], json.dumps(result, indent=1, default=repr))
        shutil.rmtree(folder / CELL_FILES["checkpoint"], ignore_errors=True)  # the final model stays
        return "done"
    except Exception:
        atomic_write_text(folder / CELL_FILES["error"], f"{time.ctime()} pid {os.getpid()}\n{traceback.format_exc()}")
        print(f"[{cell.key}] failed; traceback in {folder / CELL_FILES['error']}", flush=True)
        return "failed"
    finally:
        lock.release()
