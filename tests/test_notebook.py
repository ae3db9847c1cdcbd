def test_quickstart_notebook_runs_with_tiny_budgets(monkeypatch, run_notebook):
    monkeypatch.setenv("SB3_TEAMPREF_TINY", "1")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    outputs = run_notebook("quickstart.ipynb", timeout=300, in_folder=False)
    assert any("labels, last session" in o.get("text", "") for o in outputs)


def test_paper_figures_notebook_draws_the_shipped_results(run_notebook):
    outputs = run_notebook("paper_figures.ipynb")
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 2  # Figure 4 and the aggregate
    claims = next(o["data"]["text/markdown"] for o in outputs if "text/markdown" in o.get("data", {}))
    assert "| 1 | Specified Orchestration beats Human Flexibility with 3 policies. |" in claims
