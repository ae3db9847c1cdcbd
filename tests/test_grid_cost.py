"""The grid cost model: its fit to the shipped cells, its checked error, and the status line."""

import json
import math
from pathlib import Path

import pytest
from test_experiments import tiny_spec

from sb3_teampref.experiments.cli import main as experiment_main
from sb3_teampref.experiments.cost import (
    SHIPPED_COSTS,
    cell_work,
    fit_cost_model,
    load_measured_cells,
    remaining_core_hours,
    session_steps,
)
from sb3_teampref.experiments.runner import experiment_status
from sb3_teampref.experiments.spec import Cell, load_spec

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


@pytest.fixture(scope="module")
def measured():
    return load_measured_cells(RESULTS / "experiments")


@pytest.fixture(scope="module")
def table():
    return json.loads((RESULTS / "grid_cost.json").read_text())


@pytest.fixture(scope="module")
def fitted(measured, table):
    """The cells the JSON's fit was made on (a cell landing later is out of sample)."""
    names = set(table["fitted_cells"])
    return [c for c in measured if c.name in names]


def test_schedule_counts_the_sessions_of_the_shipped_profiles():
    mujoco = session_steps(100_000, 1000, 5000, 5000, 50, 1000)  # cpu profile, MA MuJoCo
    assert len(mujoco) == 19 and mujoco[0] == (6000, 50) and mujoco[-1] == (96_000, 950)
    highway = session_steps(100_000, 1000, 1000, 500, 25, 800)  # Table 6, MA Highway
    assert len(highway) == 32 and highway[-1] == (17_500, 800)
    spread = cell_work(load_spec("highway_learning_cpu"), Cell("MAHighwayRight-v0", "specified", "pebble", 0))
    assert (spread.sessions, spread.labels, spread.evaluations, spread.eval_episodes) == (32, 800, 20, 400)
    assert cell_work(load_spec("figure4_highway_cpu"), Cell("MAHighwayRight-v0", "specified", "sac", 0)).sessions == 0


def test_shipped_costs_are_the_fit_to_the_shipped_cells(fitted, table):
    assert len({c.name for c in fitted}) == len(table["fitted_cells"])  # every listed cell is still shipped
    fit = fit_cost_model(fitted).to_dict()
    shipped = SHIPPED_COSTS.to_dict()
    for part in ("step_seconds", "pair_seconds", "episode_seconds"):
        assert fit[part].keys() == shipped[part].keys(), part
        for key, value in fit[part].items():
            assert shipped[part][key] == pytest.approx(value, rel=1e-5), (part, key)
            assert fit["fitted_on"][part][key] == table["units"]["fitted_on"][part][key], (part, key)


def test_prediction_on_the_shipped_cells_is_within_its_reported_error(fitted, table):
    for name, reported in table["checked_per_spec"].items():
        cells = [c for c in fitted if c.spec == name]
        assert len(cells) == reported["cells"], name
        predicted = sum(SHIPPED_COSTS.predict(c.work)["train_seconds"] for c in cells)
        error = predicted / sum(c.train_seconds for c in cells) - 1
        assert error == pytest.approx(reported["in_sample"]["error"], abs=1e-4), name
        for c in cells:
            cell_error = SHIPPED_COSTS.predict(c.work)["train_seconds"] / c.train_seconds - 1
            assert abs(cell_error) <= reported["in_sample"]["max_abs_cell_error"] + 1e-4, c.key
    # the specs the JSON names as missing the 25 % target are exactly those that do
    modes = ("in_sample", "leave_one_out", "leave_one_spec_out")
    misses = {
        n
        for n, r in table["checked_per_spec"].items()
        if max(abs(r[m]["error"]) for m in modes if r[m]) > table["target_abs_error_per_spec"]
    }
    assert misses == set(table["misses"])
    assert {"bc_cheetah_cpu", "bc_highway_cpu", "figure5_cpu", "highway_learning_cpu"}.isdisjoint(
        n for n, r in table["checked_per_spec"].items() if abs(r["in_sample"]["error"]) > 0.25
    )


def test_a_step_cost_is_fitted_per_env_from_that_envs_cells(fitted):
    """MAWalker's and MAHopper's PbRL steps are their own cells' mean, not HalfCheetah's; an
    env with no cell of a learner takes the family's mean over all envs, flagged."""
    model = fit_cost_model(fitted)
    for env in ("MAWalker-v0", "MAHopper-v0", "MAHalfCheetah-v0"):
        own = [
            c
            for c in {c.cell_id: c for c in fitted}.values()
            if c.work.env_id == env and c.work.learner == "pebble" and not c.paused
        ]
        assert own, env
        step = sum((c.train_seconds - c.feedback_seconds) / c.work.steps for c in own) / len(own)
        assert model.step_seconds[f"{env}|pebble"] == pytest.approx(step, rel=1e-12), env
        assert sorted(model.fitted_on["step_seconds"][f"{env}|pebble"]) == sorted(c.name for c in own), env
        work = own[0].work
        prediction = model.predict(work)
        assert prediction["sources"]["step"] == "measured"
        assert prediction["step_seconds"] == pytest.approx(step * work.steps, rel=1e-12)
    assert model.step_seconds["MAWalker-v0|pebble"] > 1.4 * model.step_seconds["MAHalfCheetah-v0|pebble"]
    ant = cell_work(load_spec("figure5_cpu"), Cell("MAAnt-v0", "specified", "pebble", 0))
    prediction = model.predict(ant)
    assert prediction["sources"]["step"] == "family mean (no cell on MAAnt-v0)"
    assert prediction["step_seconds"] == pytest.approx(model.step_seconds["mujoco|pebble"] * ant.steps)


def test_a_feedback_cost_is_fitted_per_schedule():
    """MA Highway's sessions every 500 steps are priced from the cells that ran them, not
    pooled with those every 3 000 (3 to 10 times cheaper a labelled pair)."""
    model = SHIPPED_COSTS
    grid = dict(load_spec("figure4_highway_cpu").to_dict(), params={"feedback_freq": 500})  # bc_highway_cpu's cells
    grid["conditions"] = list(grid.pop("conditions"))
    spec = load_spec({k: v for k, v in grid.items() if k != "name"})
    dense = cell_work(spec, Cell("MAHighwayRight-v0", "specified", "pebble", 0))
    assert dense.feedback_freq == 500
    assert model.predict(dense)["sources"]["feedback"] == "measured"
    assert model.predict(dense)["feedback_seconds"] == pytest.approx(
        model.pair_seconds["MAHighwayRight-v0|pebble|feedback_freq=500"] * dense.label_sessions
    )
    sparse = cell_work(load_spec("highway_state_only_cpu"), Cell("MAHighwayRight-v0", "specified", "pebble", 0))
    assert sparse.feedback_freq == 3000 and sparse.label_sessions == dense.label_sessions
    assert model.predict(sparse)["feedback_seconds"] < model.predict(dense)["feedback_seconds"] / 2


def test_status_prints_the_predicted_remaining_core_hours(tmp_path, capsys):
    spec_file = tiny_spec(tmp_path)
    out = tmp_path / "out"
    experiment_main(["status", str(spec_file), "--out", str(out)])
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("predicted remaining: ") and line.endswith("core-hours (2 cells not done)")
    hours = float(line.split()[2])
    spec = load_spec(spec_file)
    expected = remaining_core_hours(spec, experiment_status(spec, out))
    assert hours == pytest.approx(expected, abs=0.005) and expected > 0
    assert hours < 0.05  # 500 steps a cell


def test_a_spec_whose_cells_are_all_done_has_nothing_left(tmp_path, capsys):
    spec_file = tiny_spec(tmp_path)
    spec, out = load_spec(spec_file), tmp_path / "out"
    for cell in spec.cells():  # a finished cell is one with its result.json
        (out / cell.key).mkdir(parents=True)
        (out / cell.key / "result.json").write_text("{}")
    assert remaining_core_hours(spec, experiment_status(spec, out)) == 0.0
    experiment_main(["status", str(spec_file), "--out", str(out)])
    assert capsys.readouterr().out.strip().splitlines()[-1] == "predicted remaining: 0.00 core-hours (0 cells not done)"


def test_a_resumed_cell_costs_only_its_rest():
    grid = dict(load_spec("figure4_highway_cpu").to_dict(), params={"feedback_freq": 500})  # Table 6's schedule
    grid["conditions"] = list(grid.pop("conditions"))
    spec = load_spec({k: v for k, v in grid.items() if k != "name"})
    cell = Cell("MAHighwayRight-v0", "specified", "pebble", 0)
    whole, rest = cell_work(spec, cell), cell_work(spec, cell, start=50_000)
    assert rest.steps == 50_000 and rest.sessions == 0 and rest.evaluations == 10 and whole.sessions == 32
    seconds = SHIPPED_COSTS.predict(rest)["wall_seconds"]
    assert 0 < seconds < SHIPPED_COSTS.predict(whole)["wall_seconds"] / 2 and math.isfinite(seconds)
