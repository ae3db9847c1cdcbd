import ast
import re
from pathlib import Path

import pytest
import yaml

from sb3_teampref import TeamPbrlSAC

ROOT = Path(__file__).parents[1]
ZOO_KEYS = {"n_timesteps", "env_kwargs", "n_envs", "normalize", "env_wrapper", "callback", "frame_stack"}


@pytest.mark.parametrize("path", sorted((ROOT / "zoo_configs").glob("*.yml")), ids=lambda p: p.name)
def test_every_zoo_config_entry_builds_a_model(path):
    for env_id, hyperparams in yaml.safe_load(path.read_text()).items():
        kwargs = {k: v for k, v in hyperparams.items() if k not in ZOO_KEYS}
        if "policy_kwargs" in kwargs:  # RL Zoo evaluates this string
            call = ast.parse(kwargs["policy_kwargs"], mode="eval").body
            kwargs["policy_kwargs"] = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
        kwargs["buffer_size"] = 1000  # keep the test light
        model = TeamPbrlSAC(env_id, **kwargs, **hyperparams.get("env_kwargs", {}))
        assert model.segment_length == hyperparams["segment_length"]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    test_line = [line for line in ci.splitlines() if "pytest" in line]
    assert len(test_line) == 1
    assert test_line[0].strip() in readme


def test_readme_lists_every_registered_domain():
    from sb3_teampref import team_env_ids

    readme = (ROOT / "README.md").read_text()
    for env_id in team_env_ids():
        assert re.search(rf"`{re.escape(env_id)}`", readme), env_id
