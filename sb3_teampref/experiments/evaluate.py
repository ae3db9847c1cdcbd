"""Re-evaluate a grid's kept policies, without training: another column of numbers from the same cells.

:func:`reevaluate_experiment` loads each finished cell's ``policy.zip`` (SB3's policy file, the
final policy alone) and runs it over ``episodes`` episodes from reset seed ``seed``, the way
the cell evaluates itself (:mod:`sb3_teampref.experiments.cell`):

* in the cell's evaluation env: for a PbRL cell the real human of its condition with full
  access (what :meth:`~sb3_teampref.algorithms.team_pbrl_sac.TeamPbrlSAC.make_eval_env`
  builds from the env the cell trained on), for a reference cell (``sac``, ``fastsac``)
  ``gym.make(env_id)``;
* a ``DummyVecEnv`` reseeded once with ``seed``, SB3's ``evaluate_policy`` with
  ``deterministic=True``, one torch thread, on the CPU; the success rate from
  ``info["is_success"]`` where the env reports it
  (:func:`~sb3_teampref.experiments.team_evaluation.evaluate_team`, the cell's own evaluation).

So ``episodes`` equal to the spec's ``eval_episodes`` and ``seed`` equal to
``EVAL_SEED_OFFSET + <the cell's seed>`` give the cell's own final evaluation again, to the
last bit on the CPU that trained it, where that evaluation was of the saved policy: a cell
whose ``n_timesteps`` is a multiple of ``eval_freq`` evaluates its last step before SB3's
gradient update of that step (and a feedback session there), so the policy it saved is newer
than its final evaluation. Any other pair gives a new, independent measurement.

Each cell's folder gets ``reevaluations.json``: a list of entries (``episodes``, ``seed``,
``return_mean``, ``return_std``, ``success_rate``, the per-episode ``returns``, the
``policy_sha256`` of the file evaluated, the evaluation env's kwargs and
:func:`~sb3_teampref.experiments.cell.provenance`), one per ``(episodes, seed)``: evaluating
again with the same pair replaces its entry. The output folder gets
``reevaluation_<episodes>ep_seed<seed>.csv``, one row per cell of the spec that has such an
entry, with the cell's own final evaluation beside it. Cells without a policy (not finished,
or finished before cells kept their policy) are named and skipped.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_teampref.algorithms.team_pbrl_sac import TeamPbrlSAC, eval_env_kwargs
from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.envs.registry import make_env
from sb3_teampref.experiments.cell import CELL_FILES, _entry, _reference_class, provenance, read_json, settings_mismatch
from sb3_teampref.experiments.spec import Cell, ExperimentSpec
from sb3_teampref.experiments.team_evaluation import evaluate_team

__all__ = [
    "REEVALUATION_COLUMNS",
    "Reevaluation",
    "ReevaluationError",
    "reevaluate_cell",
    "reevaluate_experiment",
    "reevaluation_env_kwargs",
    "reevaluation_table_path",
]

#: The columns of ``reevaluation_<episodes>ep_seed<seed>.csv``; ``final_return_mean`` is the
#: cell's own final evaluation (its ``eval_episodes`` from reset seed ``EVAL_SEED_OFFSET + seed``).
REEVALUATION_COLUMNS = [
    "env_id",
    "condition",
    "method",
    "seed",
    "episodes",
    "reset_seed",
    "return_mean",
    "return_std",
    "success_rate",
    "final_return_mean",
]


class ReevaluationError(ValueError):
    """Bad re-evaluation arguments, or no cell that could be re-evaluated."""


@dataclass
class Reevaluation:
    """What :func:`reevaluate_experiment` did.

    :param evaluated: cell key -> the entry written to its ``reevaluations.json``.
    :param skipped: cell key -> why it was skipped.
    :param table: the CSV written (``None`` when no cell was evaluated).
    """

    evaluated: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    table: Path | None = None


def _check_arguments(episodes: Any, seed: Any) -> None:
    if not isinstance(episodes, (int, np.integer)) or isinstance(episodes, bool) or episodes < 1:
        raise ReevaluationError(f"episodes must be a positive integer, got {episodes!r}")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ReevaluationError(f"seed must be a non-negative integer (a reset seed), got {seed!r}")


def reevaluation_table_path(out: str | Path, episodes: int, seed: int) -> Path:
    """Where the table of the ``(episodes, seed)`` re-evaluation of a grid goes."""
    return Path(out) / f"reevaluation_{episodes}ep_seed{seed}.csv"


def reevaluation_env_kwargs(spec: ExperimentSpec, cell: Cell) -> dict[str, Any]:
    """The ``gym.make(cell.env_id, ...)`` kwargs of the env a cell evaluates with.

    A reference cell evaluates on ``gym.make(env_id)``. A PbRL cell trains on
    ``gym.make(env_id, **spec.env_kwargs(cell))`` and evaluates on what ``TeamPbrlSAC`` builds
    from it (:meth:`~sb3_teampref.algorithms.team_pbrl_sac.TeamPbrlSAC.make_eval_env`): the
    human policies recorded in that env's spec, with full access.

    :param spec: the grid.
    :param cell: one of its cells.
    :return: the kwargs (``{}`` for a reference cell).
    """
    if cell.is_reference:
        return {}
    trained_on = make_env(cell.env_id, **spec.env_kwargs(cell))
    try:
        # As TeamPbrlSAC reads an env made from a registered domain.
        human_policies = trained_on.spec.kwargs.get("human_policies")
    finally:
        trained_on.close()
    return eval_env_kwargs(human_policies)


def _policy_class(spec: ExperimentSpec, cell: Cell) -> type:
    """The policy class a cell trained (``policy.zip`` holds its arguments and weights, not its class)."""
    learner = _reference_class(cell) if cell.is_reference else TeamPbrlSAC
    policy = _entry(spec, cell).get("policy", "MlpPolicy")
    if isinstance(policy, str):
        if policy not in learner.policy_aliases:
            raise ReevaluationError(
                f"{cell.key}: unknown policy {policy!r}; {learner.__name__} has {sorted(learner.policy_aliases)}"
            )
        return learner.policy_aliases[policy]
    return policy


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def reevaluate_cell(
    spec: ExperimentSpec, cell: Cell, out: str | Path, episodes: int, seed: int, device: str = "cpu"
) -> dict[str, Any]:
    """Evaluate a finished cell's ``policy.zip`` again; the entry (not written anywhere).

    :param spec: the grid.
    :param cell: a finished cell with a ``policy.zip``.
    :param out: the grid's output folder (or a report's ``cells/`` copy of it).
    :param episodes: evaluation episodes.
    :param seed: the reset seed of the first episode (the env is reseeded once).
    :param device: where the policy runs (the CPU by default, as the cells here evaluate).
    :return: ``episodes``, ``seed``, ``return_mean``, ``return_std``, ``success_rate``
        (``None`` where the env reports no ``is_success``), ``returns``, ``lengths``,
        ``policy_sha256`` and ``env_kwargs``.
    """
    _check_arguments(episodes, seed)
    path = Path(out) / cell.key / CELL_FILES["policy"]
    env_kwargs = reevaluation_env_kwargs(spec, cell)
    policy = _policy_class(spec, cell).load(str(path), device=device)
    threads = th.get_num_threads()
    th.set_num_threads(1)  # as the cell evaluated
    env = DummyVecEnv([lambda: make_env(cell.env_id, **env_kwargs)])
    try:
        scores = evaluate_team(policy, env, int(episodes), int(seed))
    finally:
        env.close()
        th.set_num_threads(threads)
    return {
        "episodes": int(episodes),
        "seed": int(seed),
        **scores,
        "policy_sha256": _sha256(path),
        "env_kwargs": env_kwargs,
    }


def _skip_reason(spec: ExperimentSpec, cell: Cell, out: Path) -> str | None:
    folder = out / cell.key
    if not (folder / CELL_FILES["result"]).exists():
        return f"not finished (no {CELL_FILES['result']})"
    if not (folder / CELL_FILES["policy"]).exists():
        return f"no {CELL_FILES['policy']} (finished before cells kept their final policy)"
    return settings_mismatch(spec, cell, out)


def _final_return(folder: Path) -> float | None:
    """The return of a cell's own final evaluation."""
    final = (read_json(folder / CELL_FILES["result"]) or {}).get("final")
    if final is None:
        evaluations = read_json(folder / CELL_FILES["evaluations"]) or []
        final = evaluations[-1] if evaluations else None
    return None if final is None else final.get("return_mean")


def _write_table(spec: ExperimentSpec, out: Path, episodes: int, seed: int) -> Path:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=REEVALUATION_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for cell in spec.cells():
        folder = out / cell.key
        entries = read_json(folder / CELL_FILES["reevaluations"]) or []
        entry = next((e for e in entries if (e.get("episodes"), e.get("seed")) == (episodes, seed)), None)
        if entry is None:
            continue
        writer.writerow(
            {
                "env_id": cell.env_id,
                "condition": cell.condition,
                "method": cell.method,
                "seed": cell.seed,
                "episodes": episodes,
                "reset_seed": seed,
                "return_mean": entry["return_mean"],
                "return_std": entry["return_std"],
                "success_rate": entry["success_rate"],
                "final_return_mean": _final_return(folder),
            }
        )
    path = reevaluation_table_path(out, episodes, seed)
    atomic_write_text(path, buffer.getvalue())
    return path


def reevaluate_experiment(
    spec: ExperimentSpec,
    out: str | Path,
    episodes: int,
    seed: int,
    cells: Sequence[Cell] | None = None,
    log: Callable[[str], None] = print,
) -> Reevaluation:
    """Re-evaluate every finished cell's ``policy.zip``; write ``reevaluations.json`` and the table.

    :param spec: the grid.
    :param out: its output folder (or a report's ``cells/`` copy of it).
    :param episodes: evaluation episodes per cell (at least 1).
    :param seed: the reset seed of each cell's first episode (the same for every cell; the
        cells' own evaluations use ``EVAL_SEED_OFFSET + <cell seed>``).
    :param cells: the cells to consider (default: all of the spec's).
    :param log: where the lines go: one per cell evaluated or skipped (with the reason), and a
        summary.
    :return: the entries written, the cells skipped and the table's path.
    :raises ReevaluationError: for ``episodes`` < 1 or a negative ``seed`` (before any work),
        and when no cell at all could be evaluated.
    """
    _check_arguments(episodes, seed)
    out = Path(out)
    cells = spec.cells() if cells is None else list(cells)
    outcome = Reevaluation()
    stamp = {**provenance(), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    for cell in cells:
        reason = _skip_reason(spec, cell, out)
        if reason is not None:
            outcome.skipped[cell.key] = reason
            log(f"[{cell.key}] skipped: {reason}")
            continue
        folder = out / cell.key
        entry = {**reevaluate_cell(spec, cell, out, episodes, seed), **stamp}
        path = folder / CELL_FILES["reevaluations"]
        kept = [e for e in read_json(path) or [] if (e.get("episodes"), e.get("seed")) != (entry["episodes"], entry["seed"])]
        atomic_write_text(path, json.dumps([*kept, entry], indent=1, default=repr))
        outcome.evaluated[cell.key] = entry
        final = _final_return(folder)
        compare = f" (its final evaluation: {final:.1f})" if final is not None else ""
        log(
            f"[{cell.key}] {episodes} episodes from reset seed {seed}: "
            f"return {entry['return_mean']:.1f} +/- {entry['return_std']:.1f}{compare}"
        )
    log(f"re-evaluated {len(outcome.evaluated)} cells, skipped {len(outcome.skipped)}")
    if not outcome.evaluated:
        raise ReevaluationError(
            f"no cell in {out} could be re-evaluated ({len(outcome.skipped)} skipped): "
            f"a cell needs {CELL_FILES['result']} and {CELL_FILES['policy']}"
        )
    outcome.table = _write_table(spec, out, int(episodes), int(seed))
    log(str(outcome.table))
    return outcome
