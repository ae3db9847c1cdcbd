"""Run a grid's cells on an existing engine: a local process pool, or a Ray cluster.

* ``local`` (default): :class:`concurrent.futures.ProcessPoolExecutor`, one fresh process per
  cell (``spawn``, ``max_tasks_per_child=1``), ``workers`` cells at a time. No server needed.
  A worker dies with the runner (Linux ``PR_SET_PDEATHSIG``), so ``kill -9`` of the runner
  leaves no orphan training. ``workers=0`` runs the cells in this process instead, one after
  another (as PyTorch's ``DataLoader(num_workers=0)``): no process start-up per cell, for short
  grids, tests and debugging (a breakpoint in a cell stops this process). Each cell seeds all
  its random streams itself, so it gives the same numbers as in a fresh worker.
* ``ray``: each cell is a Ray task with ``num_cpus=1`` on an existing cluster
  (``address="auto"`` after ``ray start``, or Ray's SLURM / Kubernetes launchers), writing to a
  folder all nodes share; a task whose worker dies is retried and resumes from its checkpoint.
  Uses the Ray session already initialised in this process, if any.

Nothing here schedules: the engines do. A finished cell (``result.json``) is skipped; an
unfinished one resumes from its checkpoint; a failed one keeps its traceback while the others
go on. Specs may share an output folder, and so their common cells, only where those cells'
settings agree (:func:`~sb3_teampref.experiments.cell.cell_settings`): otherwise nothing runs.
A progress bar shows cells and steps, read from each cell's ``progress.json``.

Forking (the spec's ``fork``, on by default): cells that fork from their seed's ``specified``
cell at the access budget (:func:`~sb3_teampref.experiments.fork.fork_step`) are submitted
after all other cells; one that starts while its ``specified`` cell runs toward the budget
step waits for the snapshot, and trains from step 0 if none comes
(:func:`~sb3_teampref.experiments.fork.wait_for_snapshot`), so nothing blocks for good.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.experiments.cell import CELL_FILES, cell_is_locked, read_json, run_cell, settings_mismatch
from sb3_teampref.experiments.fork import fork_step
from sb3_teampref.experiments.spec import Cell, ExperimentSpec, ExperimentSpecError

__all__ = ["BACKENDS", "CellStatus", "describe_status", "experiment_status", "filter_cells", "run_experiment"]

BACKENDS = ("local", "ray")
_CELL_FIELDS = {"env": "env_id", "env_id": "env_id", "condition": "condition", "method": "method", "seed": "seed"}


def filter_cells(cells: Sequence[Cell], only: Sequence[str] = ()) -> list[Cell]:
    """The cells matching every ``KEY=VALUE[,VALUE...]`` of ``only`` (keys: env, condition, method, seed)."""
    selected = list(cells)
    for item in only:
        key, sep, values = item.partition("=")
        if not sep or key not in _CELL_FIELDS:
            raise ExperimentSpecError(
                f"--only {item!r}: expected KEY=VALUE with KEY one of {sorted(set(_CELL_FIELDS) - {'env_id'})}"
            )
        wanted = set(values.split(","))
        attr = _CELL_FIELDS[key]
        known = {str(getattr(c, attr)) for c in cells}
        unknown = wanted - known
        if unknown:
            raise ExperimentSpecError(f"--only {item!r}: no cell has {key} {sorted(unknown)}; the grid has {sorted(known)}")
        selected = [c for c in selected if str(getattr(c, attr)) in wanted]
    return selected


@dataclass
class CellStatus:
    """Where one cell stands: ``state`` is done, running, failed or todo."""

    cell: Cell
    state: str
    timestep: int
    n_timesteps: int
    error: str | None = None


def experiment_status(spec: ExperimentSpec, out: str | Path, cells: Sequence[Cell] | None = None) -> list[CellStatus]:
    """The state and the steps reached of every cell (default: all of the spec's)."""
    statuses = []
    for cell in spec.cells() if cells is None else cells:
        folder = Path(out) / cell.key
        n = spec.n_timesteps[cell.env_id]
        progress = read_json(folder / CELL_FILES["progress"]) or {}
        timestep = int(progress.get("timestep", 0))
        error = None
        if (folder / CELL_FILES["result"]).exists():
            state, timestep = "done", n
        elif cell_is_locked(folder):
            state = "running"
        elif (folder / CELL_FILES["error"]).exists():
            state = "failed"
            lines = (folder / CELL_FILES["error"]).read_text().strip().splitlines()
            error = lines[-1] if lines else ""
        else:
            state = "todo"
            checkpoint = read_json(folder / CELL_FILES["checkpoint"] / "state.json") or {}
            timestep = int(checkpoint.get("timestep", 0))  # where a resume starts
        statuses.append(CellStatus(cell, state, timestep, n, error))
    return statuses


def _die_with_parent() -> None:
    """Pool initializer: on Linux, the worker gets SIGKILL when the runner dies."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class _Progress:
    """A progress bar over all selected cells' steps, refreshed from their progress files."""

    def __init__(self, spec: ExperimentSpec, out: Path, cells: Sequence[Cell], show: bool):
        from tqdm.auto import tqdm

        self.spec, self.out, self.cells = spec, out, list(cells)
        total = sum(spec.n_timesteps[c.env_id] for c in self.cells)
        self.bar = tqdm(total=total, unit="step", disable=not show, dynamic_ncols=True, smoothing=0.05)
        self.refresh()

    def refresh(self) -> None:
        statuses = experiment_status(self.spec, self.out, self.cells)
        counts = {s: sum(st.state == s for st in statuses) for s in ("done", "running", "failed", "todo")}
        self.bar.n = sum(st.timestep for st in statuses)
        self.bar.set_description(
            f"cells {counts['done']}/{len(statuses)} done, {counts['running']} running, {counts['failed']} failed"
        )
        self.bar.refresh()

    def close(self) -> None:
        self.refresh()
        self.bar.close()


def _run_in_process(spec: ExperimentSpec, out: Path, cells: Sequence[Cell], verbose: int, progress: _Progress) -> dict:
    """``workers=0``: the cells one after another in this process (:func:`run_cell` never raises for a failed cell)."""
    outcomes: dict[str, str] = {}
    for cell in cells:
        outcomes[cell.key] = run_cell(spec, cell, out, verbose)
        progress.refresh()
    return outcomes


def _run_local(spec: ExperimentSpec, out: Path, cells: Sequence[Cell], workers: int, verbose: int, progress: _Progress) -> dict:
    if workers == 0:
        return _run_in_process(spec, out, cells, verbose, progress)
    context = multiprocessing.get_context("spawn")
    outcomes: dict[str, str] = {}
    with cf.ProcessPoolExecutor(workers, mp_context=context, initializer=_die_with_parent, max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_cell, spec, cell, out, verbose): cell for cell in cells}
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=2.0)
            for future in done:
                try:
                    outcomes[futures[future].key] = future.result()
                except Exception as error:  # the worker process itself died
                    outcomes[futures[future].key] = "failed"
                    print(f"[{futures[future].key}] worker died: {error!r}", flush=True)
            progress.refresh()
    return outcomes


def _run_ray(
    spec: ExperimentSpec, out: Path, cells: Sequence[Cell], address: str | None, verbose: int, progress: _Progress
) -> dict:
    try:
        import ray
    except ImportError:
        raise SystemExit("--backend ray needs the cluster extra: pip install 'sb3_teampref[cluster]'") from None
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=bool(verbose))
    task = ray.remote(num_cpus=1, max_retries=3)(run_cell)
    refs = {task.remote(spec, cell, str(out), verbose): cell for cell in cells}
    outcomes: dict[str, str] = {}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=len(pending), timeout=2.0)
        for ref in done:
            try:
                outcomes[refs[ref].key] = ray.get(ref)
            except Exception as error:  # ray.exceptions.RayError: retries spent
                outcomes[refs[ref].key] = "failed"
                print(f"[{refs[ref].key}] Ray task failed: {error!r}", flush=True)
        progress.refresh()
    return outcomes


def run_experiment(
    spec: ExperimentSpec,
    out: str | Path,
    workers: int = 2,
    backend: str = "local",
    address: str | None = None,
    only: Sequence[str] = (),
    verbose: int = 0,
    progress_bar: bool = True,
) -> dict[str, str]:
    """Run every cell of ``spec`` not finished in ``out``; return ``{cell key: outcome}``.

    :param spec: the checked grid (:func:`~sb3_teampref.experiments.spec.load_spec`).
    :param out: the output folder; it may already hold cells of an earlier run.
    :param workers: local backend: cells at a time (each uses one core, in a fresh process); ``0``
        runs them one after another in this process (no process start-up; for short grids,
        tests and debugging).
    :param backend: ``"local"`` or ``"ray"``.
    :param address: Ray's cluster address (``"auto"``), default: a local Ray.
    :param only: ``KEY=VALUE`` filters (:func:`filter_cells`).
    :param verbose: 1 prints each cell's evaluations and feedback sessions.
    :param progress_bar: show a progress bar of cells and steps.
    :return: ``"done"``, ``"failed"`` or ``"locked"`` (running elsewhere) per cell run now.
    """
    if backend not in BACKENDS:
        raise ExperimentSpecError(f"unknown backend {backend!r}; choose one of {list(BACKENDS)}")
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 0:
        raise ExperimentSpecError(f"workers must be an integer >= 0 (0: in this process), got {workers!r}")
    out = Path(out).resolve()
    cells = filter_cells(spec.cells(), only)
    mismatched = [m for m in (settings_mismatch(spec, c, out) for c in cells) if m is not None]
    if mismatched:
        raise ExperimentSpecError(
            f"{len(mismatched)} cell(s) in {out} were made with other settings than spec {spec.name!r}, so they are "
            f"not reused; give another --out. {mismatched[0]}"
        )
    out.mkdir(parents=True, exist_ok=True)
    saved = read_json(out / "spec.json")
    if saved is not None and saved != json.loads(json.dumps(spec.to_dict())):
        shutil.copy(out / "spec.json", out / f"spec.{int(time.time())}.json")  # keep what the earlier cells ran with
    atomic_write_text(out / "spec.json", json.dumps(spec.to_dict(), indent=1))
    todo = [c for c in cells if not (out / c.key / CELL_FILES["result"]).exists()]
    # Forking: the cells that fork from their seed's `specified` cell start after all others, so
    # that its snapshot is there (or on its way: a forking cell waits while the `specified`
    # cell runs toward its budget step, and trains from step 0 if none comes).
    todo.sort(key=lambda c: fork_step(spec, c) is not None)
    progress = _Progress(spec, out, cells, progress_bar)
    try:
        if backend == "local":
            outcomes = _run_local(spec, out, todo, workers, verbose, progress)
        else:
            outcomes = _run_ray(spec, out, todo, address, verbose, progress)
    finally:
        progress.close()
    return outcomes


def describe_status(statuses: Sequence[CellStatus]) -> str:
    """A plain-text table of :func:`experiment_status`."""
    lines = [f"{'cell':60s} {'state':8s} {'steps':>17s}"]
    for st in statuses:
        lines.append(f"{st.cell.key:60s} {st.state:8s} {st.timestep:>8d}/{st.n_timesteps:<8d}")
        if st.error:
            lines.append(f"    {st.error}")
    counts = {s: sum(st.state == s for st in statuses) for s in ("done", "running", "failed", "todo")}
    lines.append(", ".join(f"{n} {s}" for s, n in counts.items()))
    return "\n".join(lines)
