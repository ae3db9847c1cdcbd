"""The grid cost model: its fit to the shipped cells, its checked error, and the status line."""

import json
import math
from pathlib import Path

import pytest
from test_experiments import tiny_spec

from sb3_teampref.experiments.cli import main as experiment_main
from sb3_teampref.experiments.cost import (
    FITTED_REPORTS,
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


def test_schedule_counts_the_sessions_of_the_shipped_profiles():
    mujoco = session_steps(100_000, 1000, 5000, 5000, 50, 1000)  # cpu profile, MA MuJoCo
    assert len(mujoco) == 19 and mujoco[0] == (6000, 50) and mujoco[-1] == (96_000, 950)
    highway = session_steps(100_000, 1000, 1000, 500, 25, 800)  # Table 6, MA Highway
    assert len(highway) == 32 and highway[-1] == (17_500, 800)
    spread = cell_work(load_spec("highway_learning_cpu"), Cell("MAHighwayRight-v0", "specified", "pebble", 0))
    assert (spread.sessions, spread.labels, spread.evaluations, spread.eval_episodes) == (32, 800, 20, 400)
    assert cell_work(load_spec("figure4_highway_cpu"), Cell("MAHighwayRight-v0", "specified", "sac", 0)).sessions == 0


def test_shipped_costs_are_the_fit_to_the_shipped_cells():
    fitted = fit_cost_model(load_measured_cells(RESULTS / "experiments", FITTED_REPORTS)).to_dict()
    shipped = SHIPPED_COSTS.to_dict()
    for part in ("step_seconds", "pair_seconds", "episode_seconds"):
        assert fitted[part].keys() == shipped[part].keys(), part
        for key, value in fitted[part].items():
            assert shipped[part][key] == pytest.approx(value, rel=1e-5), (part, key)


def test_prediction_on_the_shipped_cells_is_within_its_reported_error(measured, table):
    assert set(FITTED_REPORTS) <= set(table["checked_per_spec"])
    for name, reported in table["checked_per_spec"].items():
        if name not in FITTED_REPORTS:
            continue  # a growing report's numbers move with each cell that lands: benchmarks/grid_cost.py
        cells = [c for c in measured if c.spec == name]
        predicted = sum(SHIPPED_COSTS.predict(c.work)["train_seconds"] for c in cells)
        error = predicted / sum(c.train_seconds for c in cells) - 1
        assert error == pytest.approx(reported["in_sample"]["error"], abs=1e-4), name
        assert abs(error) <= 0.25, name  # the finished reports the fit is made on are within the target
        for c in cells:
            cell_error = SHIPPED_COSTS.predict(c.work)["train_seconds"] / c.train_seconds - 1
            assert abs(cell_error) <= reported["in_sample"]["max_abs_cell_error"] + 1e-4, c.key
    # leave one out, every fitted report is within 25 %, as the JSON reports (the growing
    # reports are checked out of sample, and the JSON says where they miss)
    misses = {n for n, r in table["checked_per_spec"].items() if abs(r["leave_one_out"]["error"]) > 0.25}
    assert not misses & set(FITTED_REPORTS)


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
