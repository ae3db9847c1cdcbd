import re
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    test_line = [line for line in ci.splitlines() if "pytest" in line]
    assert len(test_line) == 1
    assert test_line[0].strip() in readme


def test_the_domains_page_lists_every_registered_domain():
    from sb3_teampref import team_env_ids

    page = (ROOT / "docs" / "guide" / "domains.md").read_text()
    for env_id in team_env_ids():
        assert re.search(rf"`{re.escape(env_id)}`", page), env_id
