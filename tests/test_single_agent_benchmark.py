"""benchmarks/single_agent_vs_imitation.py (issue 41, item 2): imitation's schedule matches PEBBLE's
sessions, and bad input is refused by name before any run starts or any file is written."""

import math
import sys
from pathlib import Path

import pytest
from conftest import load_benchmark

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "single_agent_vs_imitation.py"


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("single_agent_vs_imitation")


def test_imitation_gets_pebbles_labels_rounds_and_steps(bench):
    from sb3_teampref.algorithms.pbrl_config import PBRL_DEFAULTS
    from sb3_teampref.experiments.cost import session_steps

    schedule = PBRL_DEFAULTS["mujoco"]
    sessions = session_steps(100_000, 1000, 5000, 10_000, 14, 1400)
    plan = bench.imitation_schedule(100_000, [labels for _, labels in sessions], schedule)
    assert len(sessions) == 10 and sessions[-1] == (96_000, 140)
    # PreferenceComparisons.train: num_iterations + 1 rounds, total_timesteps // num_iterations steps after each
    rounds = plan["num_iterations"] + 1
    assert rounds == 10 and rounds * (plan["total_timesteps"] // plan["num_iterations"]) == 100_000
    first = int(plan["total_comparisons"] * plan["initial_comparison_frac"])
    assert first == 14 and plan["labels_per_round"] == [14] * 10 and plan["total_comparisons"] == 140
    # each round draws its pairs from every step since the last one, no extra rollout
    assert math.ceil(plan["transition_oversampling"] * 2 * 14 * plan["fragment_length"]) == 10_000


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--steps", "100001"], "--steps 100001 is no multiple of its 10 feedback sessions"),
        (["--steps", "5000"], "--steps 5000 holds 0 feedback session(s)"),
        (["--env", "HalfCheetah-v3"], "--env 'HalfCheetah-v3'"),
        (["--arms", "pebble", "bpref"], "--arms ['bpref']"),
        (["--eval-episodes", "0"], "--eval-episodes must be a positive integer, got 0"),
        (["--arms", "imitation"], "the imitation arm needs --imitation-venv"),
        (["--arms", "imitation", "--imitation-venv", "/nonexistent/venv"], "--imitation-venv /nonexistent/venv: no"),
    ],
)
def test_bad_input_is_named_before_any_work(bench, monkeypatch, capsys, argv, message):
    name = "test_single_agent_bad_input"
    monkeypatch.setattr(sys, "argv", [str(SCRIPT), "--name", name, *argv])
    with pytest.raises(SystemExit) as exit_info:
        bench.main()
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (bench.RESULTS / f"{name}_runs").exists() and not (bench.RESULTS / f"{name}.json").exists()
