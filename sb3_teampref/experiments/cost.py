"""What a grid's cells cost, in core-hours, from per-unit costs fitted to the shipped cells.

A cell's *work* (:class:`CellWork`, :func:`cell_work`) is counted from its spec: env steps
(each one a gradient update once past ``learning_starts``), feedback sessions from the
schedule (first after ``learning_starts + unsupervised_steps``, then every ``feedback_freq``
steps while ``max_labels`` lasts, ``queries_per_session`` each; a spec's ``params`` override
the profile), and evaluations (``eval_freq``, ``eval_episodes``). A :class:`CostModel` prices
that work with seconds measured per unit (:func:`fit_cost_model`):

* a training step (env step and its update, one torch thread, beside one other training on a
  2-core machine as the shipped grids ran), per env and learner (``sac``, ``fastsac``, a PbRL
  method) from that env's cells; an env with no cell of that learner takes its family's mean
  over all envs' cells, flagged ``family mean (no cell on <env>)``;
* a feedback session's seconds per labelled pair it trains on (a session at ``L`` labels
  costs ``L`` times that: the reward model's epochs grow with the labelled set), per env,
  method and ``feedback_freq`` (sessions close together train more epochs: MA Highway's
  sessions every 500 steps cost 3 to 10 times those every 3 000); an env with no cell at that
  schedule takes its family's mean at it, then its own over all schedules, then its family's
  (each flagged);
* an evaluation episode's seconds (evaluation and checkpoint, not in ``train_seconds``).

Each unit is the *mean* over the distinct cells without pauses: the target is a grid's
total, and the load beside a cell (the other training, or more) is part of what it costs;
the mean carries it as often as the shipped cells met it.

Env steps and updates are not priced apart: every shipped cell has ``updates = steps -
learning_starts`` (1 000), so no fit can tell them apart. A unit with no cell of its own is
*transferred* and flagged: another family's learner-to-PEBBLE ratio, the ``paper`` profile's
step from the ratio measured in turns in one process (:data:`PAPER_STEP_RATIO`).

:data:`SHIPPED_COSTS` is the fit to the shipped cells (``benchmarks/grid_cost.py`` refits it,
checks each cell's ``train_seconds`` and writes ``benchmarks/results/grid_cost.json``, whose
``fitted_cells`` lists the cells it was fitted on and ``units.fitted_on`` which cells gave each
unit: a cell landing later is checked out of sample); ``sb3-teampref experiment status SPEC``
prints :func:`remaining_core_hours` with it.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_teampref.algorithms.pbrl_config import PBRL_DEFAULTS, method_preset
from sb3_teampref.envs.registry import DOMAINS, env_family
from sb3_teampref.experiments.spec import Cell, ExperimentSpec

__all__ = [
    "FEEDBACK_SHARE_LIMIT",
    "PAPER_STEP_RATIO",
    "PAUSE_FACTOR",
    "SB3_UPDATE_COMMITS",
    "SHIPPED_COSTS",
    "CellWork",
    "CostModel",
    "MeasuredCell",
    "cell_work",
    "fit_cost_model",
    "load_measured_cells",
    "predict_spec",
    "remaining_core_hours",
    "session_steps",
]

#: One training step under the ``paper`` profile (2 x 1024 networks, batch 1024) over one under
#: ``cpu`` (2 x 256, batch 256), per family: SB3 SAC's steps timed in turns in one process
#: (``benchmarks/grid_cost.py`` before this model; no paper-scale cell has run).
PAPER_STEP_RATIO: dict[str, float] = {"mujoco": 29.92, "highway": 29.57}
#: Commits whose TeamPbrlSAC ran SB3's own SAC update (before it took FastSAC's at 419e4c5):
#: their PbRL cells are learner ``"<method>@sb3_update"``, a learner no new cell runs.
SB3_UPDATE_COMMITS: tuple[str, ...] = ("31dedcc",)
#: An interval between two evaluations whose training seconds, less its share of the feedback
#: seconds, exceed this many times the cell's median interval is taken as a pause (SIGSTOP).
PAUSE_FACTOR = 2.5
#: Intervals whose share of the feedback seconds is more than this part of their seconds are
#: not searched for pauses: a session's seconds are not spread by labels exactly (SURF's later
#: sessions run more epochs), so the rest there says nothing.
FEEDBACK_SHARE_LIMIT = 0.25


@dataclass(frozen=True)
class CellWork:
    """The work of a cell (or of the rest of one) in the units a :class:`CostModel` prices.

    :param env_id: the team env.
    :param family: its domain family (``"mujoco"``, ``"highway"``).
    :param learner: ``"sac"``, ``"fastsac"`` or the PbRL method.
    :param profile: the spec's profile (``"paper"`` scales the step).
    :param steps: env steps (each with its update past ``learning_starts``).
    :param updates: gradient updates (``steps`` less the seed phase), counted, not priced apart.
    :param sessions: feedback sessions.
    :param labels: labels queried.
    :param label_sessions: the labelled pairs each session trains on, summed over sessions.
    :param evaluations: evaluations.
    :param eval_episodes: evaluation episodes, all evaluations together.
    :param feedback_freq: env steps between feedback sessions (0: a reference, no sessions).
    """

    env_id: str
    family: str
    learner: str
    profile: str
    steps: int
    updates: int
    sessions: int = 0
    labels: int = 0
    label_sessions: int = 0
    evaluations: int = 0
    eval_episodes: int = 0
    feedback_freq: int = 0


def session_steps(
    n_timesteps: int, learning_starts: int, unsupervised_steps: int, feedback_freq: int, queries_per_session: int, max_labels: int
) -> list[tuple[int, int]]:
    """The feedback sessions of a PbRL cell: ``(env step, labels after it)`` each.

    The first comes after the seed phase and PEBBLE's pre-training, the next every
    ``feedback_freq`` steps while labels are left, the last possibly with fewer queries.

    :param n_timesteps: the cell's env steps.
    :param learning_starts: the seed phase.
    :param unsupervised_steps: PEBBLE's pre-training steps after it.
    :param feedback_freq: env steps between sessions.
    :param queries_per_session: queries per session.
    :param max_labels: the label budget.
    """
    sessions, labels, t = [], 0, max(learning_starts + unsupervised_steps, 1)
    while t <= n_timesteps and labels < max_labels:
        labels += min(queries_per_session, max_labels - labels)
        sessions.append((t, labels))
        t += feedback_freq
    return sessions


def _schedule(spec: ExperimentSpec, cell: Cell) -> dict[str, int]:
    from sb3_teampref.experiments.cell import cell_hyperparams

    family = env_family(cell.env_id)
    params = cell_hyperparams(spec, cell)
    schedule = {**PBRL_DEFAULTS[family], **{k: params[k] for k in PBRL_DEFAULTS[family] if k in params}}
    schedule.update({k: v for k, v in method_preset(cell.method, family).items() if k != "method" and k not in params})
    schedule["learning_starts"] = int(params.get("learning_starts", 100))  # SB3's default
    return {k: int(v) for k, v in schedule.items()}


def cell_work(spec: ExperimentSpec, cell: Cell, start: int = 0) -> CellWork:
    """The work of ``cell`` from env step ``start`` (a checkpoint's) to its end.

    :param spec: the cell's spec.
    :param cell: the cell.
    :param start: the env steps already done (0: the whole cell).
    """
    n = spec.n_timesteps[cell.env_id]
    schedule = _schedule(spec, cell)
    family = env_family(cell.env_id)
    steps = max(n - start, 0)
    updates = max(n - max(start, schedule["learning_starts"]), 0)
    every = []
    if not cell.is_reference:
        every = session_steps(n, *(schedule[k] for k in _SCHEDULE_ORDER))
    sessions = [(t, labels) for t, labels in every if t > start]
    before = [labels for t, labels in every if t <= start]
    evaluations = sum(1 for t in range(spec.eval_freq, n, spec.eval_freq) if t > start) + (1 if steps else 0)
    return CellWork(
        env_id=cell.env_id,
        family=family,
        learner=cell.method,
        profile=spec.profile,
        steps=steps,
        updates=updates,
        sessions=len(sessions),
        labels=(sessions[-1][1] - (before[-1] if before else 0)) if sessions else 0,
        label_sessions=sum(labels for _, labels in sessions),
        evaluations=evaluations,
        eval_episodes=evaluations * spec.eval_episodes,
        feedback_freq=0 if cell.is_reference else schedule["feedback_freq"],
    )


@dataclass
class MeasuredCell:
    """A shipped cell: its work, its measured seconds and the pauses found in its evaluations.

    :param spec: the spec whose ``cells/`` folder holds it.
    :param key: ``env/condition/method/seed_k``.
    :param work: its work (:func:`cell_work` of the whole cell), learner with its update.
    :param train_seconds: ``result.json``'s training seconds (no evaluations, no checkpoints).
    :param wall_seconds: ``result.json``'s wall seconds.
    :param feedback_seconds: seconds in feedback sessions.
    :param git_commit: the commit that ran it.
    :param paused_seconds: seconds of the intervals taken as pauses, above the cell's median
        interval (0: none found).
    """

    spec: str
    key: str
    work: CellWork
    train_seconds: float
    wall_seconds: float
    feedback_seconds: float
    git_commit: str
    paused_seconds: float = 0.0
    paused_intervals: list[int] = field(default_factory=list)

    @property
    def cell_id(self) -> tuple[str, str]:
        """The cell itself: two specs' copies of one shared cell have the same id."""
        return (self.key, self.git_commit)

    @property
    def name(self) -> str:
        """:attr:`cell_id` as one string, ``key@commit`` (12 hex digits), as the JSON lists it."""
        return f"{self.key}@{self.git_commit[:12]}"

    @property
    def paused(self) -> bool:
        return self.paused_seconds > 0


def _learner(method: str, commit: str) -> str:
    if method in ("sac", "fastsac"):
        return method
    return f"{method}@sb3_update" if commit.startswith(SB3_UPDATE_COMMITS) else method


def _pauses(
    evaluations: Sequence[Mapping[str, Any]], sessions: Sequence[tuple[int, int]], feedback: float
) -> tuple[float, list[int]]:
    """Seconds of paused intervals (above the median), and those intervals' end steps."""
    total_weight = sum(labels for _, labels in sessions) or 1
    rows, before_t, before_s = [], 0, 0.0
    for e in evaluations:
        share = sum(labels for t, labels in sessions if before_t < t <= e["timestep"]) / total_weight * feedback
        rows.append((e["timestep"], e["train_seconds"] - before_s - share, share))
        before_t, before_s = e["timestep"], e["train_seconds"]
    if len(rows) < 3:
        return 0.0, []
    median = statistics.median(s for _, s, _ in rows)
    paused = [(t, s - median) for t, s, share in rows if s > PAUSE_FACTOR * median and share < FEEDBACK_SHARE_LIMIT * (s + share)]
    return sum(s for _, s in paused), [t for t, _ in paused]


def load_measured_cells(root: str | Path, reports: Iterable[str] | None = None) -> list[MeasuredCell]:
    """Every finished cell under ``root/<report>/cells/`` (a report's copies), with its work.

    :param root: a folder of reports, e.g. ``benchmarks/results/experiments``.
    :param reports: only these reports' folders (default: every report under ``root``).
    """
    from sb3_teampref.experiments.spec import load_spec

    cells = []
    folders = ["*"] if reports is None else list(reports)
    paths = sorted(p for folder in folders for p in Path(root).glob(f"{folder}/cells/**/result.json"))
    for result_path in paths:
        folder = result_path.parent
        config = json.loads((folder / "config.json").read_text())
        result = json.loads(result_path.read_text())
        evaluations = json.loads((folder / "evaluations.json").read_text())
        c = config["cell"]
        cell = Cell(c["env_id"], c["condition"], c["method"], int(c["seed"]))
        grid = {
            "envs": [cell.env_id],
            "conditions": [] if cell.is_reference else [cell.condition],
            "methods": [] if cell.is_reference else [cell.method],
            "seeds": [cell.seed],
            "n_timesteps": config["n_timesteps"],
            "eval_freq": config["eval_freq"],
            "eval_episodes": config["eval_episodes"],
            "profile": config["profile"],
            "references": [cell.method] if cell.is_reference else [],
        }
        spec = load_spec(grid, name=config["spec"])
        spec.params = {k: v for k, v in config["hyperparams"].items() if k not in ("method", "buffer_size")}
        work = cell_work(spec, cell)
        commit = str(config.get("git_commit") or "")
        work = CellWork(**{**work.__dict__, "learner": _learner(cell.method, commit)})
        sessions = (
            []
            if cell.is_reference
            else session_steps(spec.n_timesteps[cell.env_id], *(_schedule(spec, cell)[k] for k in _SCHEDULE_ORDER))
        )
        feedback = float(result.get("feedback_seconds") or 0.0)
        paused, intervals = _pauses(evaluations, sessions, feedback)
        cells.append(
            MeasuredCell(
                spec=folder.relative_to(root).parts[0],
                key=cell.key,
                work=work,
                train_seconds=float(result["train_seconds"]),
                wall_seconds=float(result["wall_seconds"]),
                feedback_seconds=feedback,
                git_commit=commit,
                paused_seconds=paused,
                paused_intervals=intervals,
            )
        )
    return cells


_SCHEDULE_ORDER = ("learning_starts", "unsupervised_steps", "feedback_freq", "queries_per_session", "max_labels")


@dataclass
class CostModel:
    """Seconds per unit of work, and how a cell's work is priced with them.

    :param step_seconds: ``"scope|learner"`` -> seconds per training step (scope: an env id
        or a family).
    :param pair_seconds: ``"scope|method"`` -> feedback seconds per labelled pair per session
        (scope: an env id or a family), over all schedules, and
        ``"scope|method|feedback_freq=N"`` -> the same for sessions every ``N`` env steps.
    :param episode_seconds: ``"scope"`` -> seconds per evaluation episode (with checkpoints).
    :param cells: ``"scope|learner"`` -> how many cells each step cost was fitted on.
    :param fitted_on: ``"step_seconds"``, ``"pair_seconds"``, ``"episode_seconds"`` -> each
        unit's key -> the cells (:attr:`MeasuredCell.name`) it is the mean of (empty for a
        model written out by hand, as :data:`SHIPPED_COSTS`: ``grid_cost.json`` holds them).
    """

    step_seconds: dict[str, float]
    pair_seconds: dict[str, float]
    episode_seconds: dict[str, float]
    cells: dict[str, int] = field(default_factory=dict)
    fitted_on: dict[str, dict[str, list[str]]] = field(default_factory=dict)

    def _step(self, work: CellWork) -> tuple[float, str]:
        if f"{work.env_id}|{work.learner}" in self.step_seconds:
            return self.step_seconds[f"{work.env_id}|{work.learner}"], "measured"
        if f"{work.family}|{work.learner}" in self.step_seconds:
            return self.step_seconds[f"{work.family}|{work.learner}"], f"family mean (no cell on {work.env_id})"
        base = work.learner.split("@")[0]
        pebble = self.step_seconds.get(f"{work.env_id}|pebble", self.step_seconds.get(f"{work.family}|pebble"))
        for family in sorted({d.family for d in DOMAINS.values()} - {work.family}):  # another family's ratio
            other, other_pebble = self.step_seconds.get(f"{family}|{base}"), self.step_seconds.get(f"{family}|pebble")
            if pebble is not None and other is not None and other_pebble:
                return pebble * other / other_pebble, f"transferred ({family}'s {base}/pebble ratio)"
        raise KeyError(f"no step cost for {work.learner} on {work.env_id}")

    def _pair(self, work: CellWork) -> tuple[float, str]:
        method = work.learner.split("@")[0]
        schedule = f"feedback_freq={work.feedback_freq}"
        candidates = (
            (f"{work.env_id}|{work.learner}|{schedule}", "measured"),
            (f"{work.family}|{work.learner}|{schedule}", f"family mean (no cell on {work.env_id} at {schedule})"),
            (f"{work.env_id}|{work.learner}", f"measured (all schedules; none at {schedule})"),
            (f"{work.family}|{work.learner}", f"family mean, all schedules (no cell at {schedule})"),
            (f"{work.family}|{method}", f"family mean of {method}, all schedules"),
        )
        for key, source in candidates:
            if key in self.pair_seconds:
                return self.pair_seconds[key], source
        pebble = self.pair_seconds.get(f"{work.family}|pebble")
        for family in sorted({d.family for d in DOMAINS.values()} - {work.family}):
            other, other_pebble = self.pair_seconds.get(f"{family}|{method}"), self.pair_seconds.get(f"{family}|pebble")
            if pebble is not None and other is not None and other_pebble:
                return pebble * other / other_pebble, f"transferred ({family}'s {method}/pebble ratio)"
        raise KeyError(f"no feedback cost for {method} on {work.family}")

    def _episode(self, work: CellWork) -> tuple[float, str]:
        if work.env_id in self.episode_seconds:
            return self.episode_seconds[work.env_id], "measured"
        if work.family in self.episode_seconds:
            return self.episode_seconds[work.family], f"family mean (no cell on {work.env_id})"
        raise KeyError(f"no evaluation cost on {work.env_id}")

    def predict(self, work: CellWork) -> dict[str, Any]:
        """Seconds of ``work``: ``train_seconds`` (steps and sessions), ``wall_seconds`` (and
        evaluations), the parts, and where each unit cost came from.

        :param work: a cell's work (:func:`cell_work`).
        """
        step, step_source = self._step(work)
        if work.profile == "paper":
            step, step_source = step * PAPER_STEP_RATIO[work.family], f"{step_source}, x paper profile ratio"
        pair, pair_source = self._pair(work) if work.sessions else (0.0, "none")
        episode, episode_source = self._episode(work) if work.eval_episodes else (0.0, "none")
        steps_s, feedback_s, eval_s = step * work.steps, pair * work.label_sessions, episode * work.eval_episodes
        return {
            "train_seconds": steps_s + feedback_s,
            "wall_seconds": steps_s + feedback_s + eval_s,
            "step_seconds": steps_s,
            "feedback_seconds": feedback_s,
            "evaluation_seconds": eval_s,
            "sources": {"step": step_source, "feedback": pair_source, "evaluation": episode_source},
        }

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "step_seconds": self.step_seconds,
            "pair_seconds": self.pair_seconds,
            "episode_seconds": self.episode_seconds,
            "cells": self.cells,
        }
        if self.fitted_on:
            out["fitted_on"] = self.fitted_on
        return out


def fit_cost_model(cells: Iterable[MeasuredCell]) -> CostModel:
    """Per-unit costs from measured cells: means over the distinct cells without pauses.

    Step: ``(train_seconds - feedback_seconds) / steps``, per env and per family. Feedback:
    ``feedback_seconds / label_sessions``, per env and per family, per method (learner with its
    update), over all schedules and per ``feedback_freq``. Evaluation: ``(wall_seconds - train_seconds) /
    eval_episodes``, per env and per family. Each unit records the cells it is the mean of.

    :param cells: :func:`load_measured_cells`'s cells (a cell two specs share counts once).
    """
    unique = {c.cell_id: c for c in cells if not c.paused}.values()
    parts: dict[str, dict[str, list[tuple[str, float]]]] = {"step_seconds": {}, "pair_seconds": {}, "episode_seconds": {}}
    for c in sorted(unique, key=lambda c: c.name):
        w = c.work
        for scope in (w.env_id, w.family):
            parts["step_seconds"].setdefault(f"{scope}|{w.learner}", []).append(
                (c.name, (c.train_seconds - c.feedback_seconds) / w.steps)
            )
            if w.eval_episodes:
                parts["episode_seconds"].setdefault(scope, []).append(
                    (c.name, (c.wall_seconds - c.train_seconds) / w.eval_episodes)
                )
        if w.label_sessions:
            for key in (
                f"{scope}|{w.learner}{tail}"
                for scope in (w.env_id, w.family)
                for tail in ("", f"|feedback_freq={w.feedback_freq}")
            ):
                parts["pair_seconds"].setdefault(key, []).append((c.name, c.feedback_seconds / w.label_sessions))
    means = {
        part: {k: statistics.fmean(v for _, v in rows) for k, rows in sorted(units.items())} for part, units in parts.items()
    }
    return CostModel(
        step_seconds=means["step_seconds"],
        pair_seconds=means["pair_seconds"],
        episode_seconds=means["episode_seconds"],
        cells={k: len(v) for k, v in sorted(parts["step_seconds"].items())},
        fitted_on={part: {k: [name for name, _ in rows] for k, rows in sorted(units.items())} for part, units in parts.items()},
    )


def predict_spec(spec: ExperimentSpec, model: CostModel | None = None, cells: Sequence[Cell] | None = None) -> dict[str, Any]:
    """A spec's predicted seconds and core-hours (one core per cell), whole cells.

    :param spec: the spec.
    :param model: the unit costs (default: :data:`SHIPPED_COSTS`).
    :param cells: only these cells (default: all of the spec's).
    """
    model = model or SHIPPED_COSTS
    rows = {cell.key: model.predict(cell_work(spec, cell)) for cell in (spec.cells() if cells is None else cells)}
    wall = sum(r["wall_seconds"] for r in rows.values())
    return {
        "cells": len(rows),
        "train_seconds": sum(r["train_seconds"] for r in rows.values()),
        "wall_seconds": wall,
        "core_hours": wall / 3600,
        "per_cell": rows,
    }


def remaining_core_hours(spec: ExperimentSpec, statuses: Sequence[Any], model: CostModel | None = None) -> float:
    """Predicted core-hours (wall, one core a cell) of the cells not done, each from the step
    it resumes at.

    :param spec: the spec.
    :param statuses: :func:`~sb3_teampref.experiments.runner.experiment_status`'s rows
        (``cell``, ``state``, ``timestep``).
    :param model: the unit costs (default: :data:`SHIPPED_COSTS`).
    """
    model = model or SHIPPED_COSTS
    seconds = 0.0
    for st in statuses:
        if st.state != "done":
            seconds += model.predict(cell_work(spec, st.cell, start=int(st.timestep)))["wall_seconds"]
    return seconds / 3600 if math.isfinite(seconds) else float("nan")


#: The fit to the shipped cells (``benchmarks/results/experiments/*/cells``, those listed in
#: ``grid_cost.json``'s ``fitted_cells``), as ``python benchmarks/grid_cost.py`` prints it;
#: ``tests/test_grid_cost.py`` checks it is. ``grid_cost.json``'s ``units.fitted_on`` says
#: which cells gave each unit.
SHIPPED_COSTS = CostModel(
    step_seconds={
        "MAAnt-v0|sac": 0.0286117,
        "MAHalfCheetah-v0|fastsac": 0.0147908,
        "MAHalfCheetah-v0|pebble": 0.0122262,
        "MAHalfCheetah-v0|pebble@sb3_update": 0.0282787,
        "MAHalfCheetah-v0|rune": 0.0128696,
        "MAHalfCheetah-v0|sac": 0.0258115,
        "MAHalfCheetah-v0|surf": 0.0179079,
        "MAHighwayLeft-v0|pebble": 0.0203761,
        "MAHighwayRight-v0|pebble": 0.0240815,
        "MAHighwayRight-v0|rune": 0.0370642,
        "MAHighwayRight-v0|sac": 0.026368,
        "MAHopper-v0|pebble": 0.0228057,
        "MAHopper-v0|rune": 0.029601,
        "MAHopper-v0|sac": 0.0225684,
        "MASwimmer-v0|pebble": 0.020694,
        "MASwimmer-v0|rune": 0.0144684,
        "MASwimmer-v0|sac": 0.0215743,
        "MAWalker-v0|pebble": 0.0210352,
        "MAWalker-v0|rune": 0.0234533,
        "MAWalker-v0|sac": 0.0260271,
        "highway|pebble": 0.0239131,
        "highway|rune": 0.0370642,
        "highway|sac": 0.026368,
        "mujoco|fastsac": 0.0147908,
        "mujoco|pebble": 0.0180823,
        "mujoco|pebble@sb3_update": 0.0282787,
        "mujoco|rune": 0.0226843,
        "mujoco|sac": 0.0245658,
        "mujoco|surf": 0.0179079,
    },
    pair_seconds={
        "MAHalfCheetah-v0|pebble": 0.0146302,
        "MAHalfCheetah-v0|pebble@sb3_update": 0.0380473,
        "MAHalfCheetah-v0|pebble@sb3_update|feedback_freq=5000": 0.0380473,
        "MAHalfCheetah-v0|pebble|feedback_freq=5000": 0.0146302,
        "MAHalfCheetah-v0|rune": 0.0140011,
        "MAHalfCheetah-v0|rune|feedback_freq=5000": 0.0140011,
        "MAHalfCheetah-v0|surf": 0.494621,
        "MAHalfCheetah-v0|surf|feedback_freq=5000": 0.494621,
        "MAHighwayLeft-v0|pebble": 0.00658282,
        "MAHighwayLeft-v0|pebble|feedback_freq=3000": 0.00658282,
        "MAHighwayRight-v0|pebble": 0.0447117,
        "MAHighwayRight-v0|pebble|feedback_freq=3000": 0.0204646,
        "MAHighwayRight-v0|pebble|feedback_freq=500": 0.0770413,
        "MAHighwayRight-v0|rune": 0.0198514,
        "MAHighwayRight-v0|rune|feedback_freq=3000": 0.0198514,
        "MAHopper-v0|pebble": 0.0677082,
        "MAHopper-v0|pebble|feedback_freq=5000": 0.0677082,
        "MAHopper-v0|rune": 0.081317,
        "MAHopper-v0|rune|feedback_freq=5000": 0.081317,
        "MASwimmer-v0|pebble": 0.262281,
        "MASwimmer-v0|pebble|feedback_freq=5000": 0.262281,
        "MASwimmer-v0|rune": 0.191379,
        "MASwimmer-v0|rune|feedback_freq=5000": 0.191379,
        "MAWalker-v0|pebble": 0.0421195,
        "MAWalker-v0|pebble|feedback_freq=5000": 0.0421195,
        "MAWalker-v0|rune": 0.045754,
        "MAWalker-v0|rune|feedback_freq=5000": 0.045754,
        "highway|pebble": 0.0429786,
        "highway|pebble|feedback_freq=3000": 0.0193967,
        "highway|pebble|feedback_freq=500": 0.0770413,
        "highway|rune": 0.0198514,
        "highway|rune|feedback_freq=3000": 0.0198514,
        "mujoco|pebble": 0.0507684,
        "mujoco|pebble@sb3_update": 0.0380473,
        "mujoco|pebble@sb3_update|feedback_freq=5000": 0.0380473,
        "mujoco|pebble|feedback_freq=5000": 0.0507684,
        "mujoco|rune": 0.0633064,
        "mujoco|rune|feedback_freq=5000": 0.0633064,
        "mujoco|surf": 0.494621,
        "mujoco|surf|feedback_freq=5000": 0.494621,
    },
    episode_seconds={
        "MAAnt-v0": 0.600917,
        "MAHalfCheetah-v0": 0.837587,
        "MAHighwayLeft-v0": 0.438091,
        "MAHighwayRight-v0": 0.594385,
        "MAHopper-v0": 0.355934,
        "MASwimmer-v0": 0.66281,
        "MAWalker-v0": 0.323574,
        "highway": 0.588596,
        "mujoco": 0.595888,
    },
    cells={
        "MAAnt-v0|sac": 2,
        "MAHalfCheetah-v0|fastsac": 2,
        "MAHalfCheetah-v0|pebble": 7,
        "MAHalfCheetah-v0|pebble@sb3_update": 9,
        "MAHalfCheetah-v0|rune": 3,
        "MAHalfCheetah-v0|sac": 2,
        "MAHalfCheetah-v0|surf": 2,
        "MAHighwayLeft-v0|pebble": 1,
        "MAHighwayRight-v0|pebble": 21,
        "MAHighwayRight-v0|rune": 3,
        "MAHighwayRight-v0|sac": 2,
        "MAHopper-v0|pebble": 5,
        "MAHopper-v0|rune": 5,
        "MAHopper-v0|sac": 3,
        "MASwimmer-v0|pebble": 1,
        "MASwimmer-v0|rune": 1,
        "MASwimmer-v0|sac": 3,
        "MAWalker-v0|pebble": 5,
        "MAWalker-v0|rune": 4,
        "MAWalker-v0|sac": 3,
        "highway|pebble": 22,
        "highway|rune": 3,
        "highway|sac": 2,
        "mujoco|fastsac": 2,
        "mujoco|pebble": 18,
        "mujoco|pebble@sb3_update": 9,
        "mujoco|rune": 13,
        "mujoco|sac": 13,
        "mujoco|surf": 2,
    },
)
