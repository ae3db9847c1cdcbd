"""Forking at the access budget: a forked partial cell is its unforked run, to the last digit."""

import json

import numpy as np
import pytest
from conftest import TINY_GRID_PARAMS
from test_experiments import tiny_spec

from sb3_teampref.experiments import fork as fork_module
from sb3_teampref.experiments.cell import CELL_FILES, run_cell
from sb3_teampref.experiments.fork import FORK_DIR, fork_step, fork_steps_of_source
from sb3_teampref.experiments.runner import run_experiment
from sb3_teampref.experiments.spec import Cell, ExperimentSpecError, load_spec

#: Timing fields: the only numbers of evaluations.json that differ between two runs.
_TIMINGS = ("train_seconds", "wall_seconds")
HALF = {"name": "partial_access", "access_budget": 0.5}
HALF_BC = {"name": "partial_access_bc", "access_budget": 0.5, "human_after_budget": "bc"}
#: The cloned human's fits: 50 gradient steps (HumanModel's default is 1 000), as the fork's
#: exactness does not depend on how well it clones; the grid applies them to the bc cells only.
SHORT_BC = {"human_model_kwargs": {"gradient_steps": 50}}
#: The equality tests' cells: 500 steps, evaluations at 200, 400 and 500, sessions at 200, 300
#: and 400; small networks, few reward-model epochs and short behaviour-cloning fits, as the
#: fork's exactness does not depend on their size.
EQUALITY = dict(
    n_timesteps=500,
    params={**TINY_GRID_PARAMS, "reward_epochs": 5, **SHORT_BC},
)


def _grid(tmp_path, env_id, conditions, fork, **overrides):
    folder = tmp_path / ("forked" if fork else "unforked")
    folder.mkdir()
    spec = dict(envs=[env_id], conditions=conditions, references=[], n_timesteps=600, eval_freq=200, fork=fork)
    spec.update(overrides)
    return load_spec(tiny_spec(folder, **spec)), folder / "out"


def _evaluations(folder):
    rows = json.loads((folder / CELL_FILES["evaluations"]).read_text())
    return [{k: v for k, v in row.items() if k not in _TIMINGS} for row in rows]


def _assert_same_cell(a, b):
    assert _evaluations(a) == _evaluations(b)  # every number but the timings, exactly
    labels_a, labels_b = np.load(a / CELL_FILES["labels"]), np.load(b / CELL_FILES["labels"])
    assert sorted(labels_a.files) == sorted(labels_b.files)
    for name in labels_a.files:
        np.testing.assert_array_equal(labels_a[name], labels_b[name], err_msg=name)
    result_a = json.loads((a / CELL_FILES["result"]).read_text())
    result_b = json.loads((b / CELL_FILES["result"]).read_text())
    for key in ("timestep", "labels", "feedback_sessions"):
        assert result_a[key] == result_b[key], key


def _run_both(tmp_path, env_id, conditions):
    outs = {}
    for fork in (False, True):
        spec, out = _grid(tmp_path, env_id, conditions, fork, **EQUALITY)
        if fork:  # the runner (in this process): the partial cells start after the specified one, and fork from it
            outcomes = run_experiment(spec, out, workers=0, progress_bar=False)
        else:  # in this process, too
            outcomes = {cell.key: run_cell(spec, cell, out) for cell in spec.cells()}
        assert set(outcomes.values()) == {"done"}, outcomes
        outs[fork] = (spec, out)
    spec, forked = outs[True]
    unforked = outs[False][1]
    assert not (unforked / FORK_DIR).exists()  # fork: false writes no snapshot
    for cell in spec.cells():
        config = json.loads((forked / cell.key / CELL_FILES["config"]).read_text())
        step = fork_step(spec, cell)
        if step is None:
            assert config["fork"] is None
        else:  # it did fork, from its seed's specified cell, at the budget step
            assert config["fork"]["step"] == step and config["fork"]["source"].split("/")[1] == "specified"
            assert json.loads((forked / cell.key / CELL_FILES["result"]).read_text())["fork"] == config["fork"]
            assert json.loads((unforked / cell.key / CELL_FILES["config"]).read_text())["fork"] is None
        _assert_same_cell(unforked / cell.key, forked / cell.key)
    return spec, forked


def test_forked_cells_equal_unforked_ones_on_mujoco(tmp_path):
    """MAHalfCheetah-v0, 500 steps: forks mid-episode at step 250 (between the sessions at 200 and
    300, with a behaviour-cloned human fitted at step 200 and at the budget) and at step 125
    (PEBBLE's pre-training: the state-entropy reward's running statistics travel with the
    snapshot). Two conditions sharing one snapshot: the Highway test."""
    early = {"name": "early_access", "access_budget": 0.25}
    _, forked = _run_both(tmp_path, "MAHalfCheetah-v0", ["specified", HALF_BC, early])
    snapshots = sorted(p.name for p in (forked / FORK_DIR / "MAHalfCheetah-v0" / "pebble" / "seed_0").iterdir())
    assert snapshots == ["step_125", "step_250"]  # one per budget step


def test_forked_cells_equal_unforked_ones_on_highway(tmp_path):
    """MAHighwayRight-v0: short episodes, so the fork carries finished training episodes too; both
    conditions at 0.5 fork from one snapshot."""
    spec, forked = _run_both(tmp_path, "MAHighwayRight-v0", ["specified", HALF, HALF_BC])
    evaluations = json.loads((forked / spec.cells()[1].key / CELL_FILES["evaluations"]).read_text())
    assert any(row["training_episodes"] for row in evaluations)
    assert [p.name for p in (forked / FORK_DIR / "MAHighwayRight-v0" / "pebble" / "seed_0").iterdir()] == ["step_250"]


def test_fork_spec_option_and_which_cells_fork(tmp_path):
    spec = load_spec(
        tiny_spec(
            tmp_path,
            envs=["MAHalfCheetah-v0"],
            conditions=["specified", "no_access", "partial_access", "flexible"],
            n_timesteps=1000,
        )
    )
    assert spec.fork is True and spec.to_dict()["fork"] is True
    cells = {c.condition: c for c in spec.cells() if not c.is_reference}
    assert fork_step(spec, cells["partial_access"]) == 100  # MuJoCo's H_B = 0.1
    assert fork_step(spec, cells["no_access"]) is None and fork_step(spec, cells["flexible"]) is None
    assert fork_steps_of_source(spec, cells["specified"]) == [100]
    assert fork_steps_of_source(spec, cells["partial_access"]) == []
    off = load_spec(tiny_spec(tmp_path, conditions=["specified", "partial_access"], fork=False))
    assert fork_step(off, Cell("MAHopper-v0", "partial_access", "pebble", 0)) is None
    with pytest.raises(ExperimentSpecError, match="fork=1 must be true or false"):
        load_spec(tiny_spec(tmp_path, fork=1))


def test_a_partial_cell_without_a_snapshot_trains_from_step_0(tmp_path, monkeypatch):
    """No specified cell runs: the partial cell waits only for it to start, then trains from
    step 0 and records no fork."""
    monkeypatch.setattr(fork_module, "_WAIT_START_S", 0.0)
    spec, out = _grid(tmp_path, "MAHalfCheetah-v0", ["specified", HALF], True, n_timesteps=300, eval_freq=300)
    cell = Cell("MAHalfCheetah-v0", "partial_access", "pebble", 0)
    assert run_cell(spec, cell, out) == "done"
    assert json.loads((out / cell.key / CELL_FILES["config"]).read_text())["fork"] is None


def test_a_forked_cell_resumes_from_its_own_checkpoint(tmp_path, monkeypatch):
    """Killed after the fork, a forked cell resumes from its own (normal) checkpoint, with its own
    condition's env and human model, and keeps the record of its fork."""
    import sb3_teampref.experiments.team_evaluation as team_evaluation
    from sb3_teampref import TeamPbrlSAC

    spec, out = _grid(tmp_path, "MAHalfCheetah-v0", ["specified", HALF_BC], True, params={**TINY_GRID_PARAMS, **SHORT_BC})
    source, cell = spec.cells()
    assert run_cell(spec, source, out) == "done"
    evaluate, calls = team_evaluation.evaluate_policy, []  # the cells evaluate through evaluate_team

    def dies_at_the_last_evaluation(model, *args, **kwargs):
        calls.append(model.num_timesteps)
        if model.num_timesteps == 600:
            raise RuntimeError("killed")
        return evaluate(model, *args, **kwargs)

    monkeypatch.setattr(team_evaluation, "evaluate_policy", dies_at_the_last_evaluation)
    assert run_cell(spec, cell, out) == "failed"
    assert calls == [400, 600]  # forked at 300: the evaluations at 200 came with the snapshot
    monkeypatch.setattr(team_evaluation, "evaluate_policy", evaluate)
    checkpoint = json.loads((out / cell.key / CELL_FILES["checkpoint"] / "state.json").read_text())
    assert checkpoint["timestep"] >= 400 and checkpoint["fork"]["step"] == 300
    assert run_cell(spec, cell, out) == "done"
    result = json.loads((out / cell.key / CELL_FILES["result"]).read_text())
    assert result["fork"]["step"] == 300 and result["timestep"] == 600
    assert json.loads((out / cell.key / CELL_FILES["config"]).read_text())["fork"] == result["fork"]
    model = TeamPbrlSAC.load(out / cell.key / CELL_FILES["model"])
    assert (model.access_budget, model.human_after_budget) == (0.5, "bc") and model.human_model.fitted
    assert model.get_env().get_attr("access_budget")[0] == 0.5


def test_a_partial_cell_does_not_wait_for_a_resumed_specified_cell(tmp_path):
    """A specified cell that resumes before the budget step is not the exact prefix: it says so
    (``step_<B>.none``), and its partial cells train from step 0 at once."""
    spec, out = _grid(tmp_path, "MAHalfCheetah-v0", ["specified", HALF], True)
    source, cell = spec.cells()
    folder = fork_module.snapshot_folder(out, source, 300)
    fork_module.no_snapshot(folder)
    assert folder.with_name("step_300.none").exists()
    assert fork_module.wait_for_snapshot(spec, cell, out, 300, {}, None) is None
