"""Names the CLI move took out of library modules still import from their old paths (issue 38)."""

import subprocess
import sys

import pytest


def test_the_moved_cli_names_import_from_their_old_paths_as_the_same_objects():
    import sb3_teampref.cli.diversity
    import sb3_teampref.cli.evaluation
    import sb3_teampref.cli.train_oracle
    from sb3_teampref.evaluation import main as evaluation_main
    from sb3_teampref.humans.diversity import flexibility_report
    from sb3_teampref.humans.diversity import main as diversity_main
    from sb3_teampref.humans.train_oracle import main as train_oracle_main

    assert flexibility_report is sb3_teampref.cli.diversity.flexibility_report
    assert diversity_main is sb3_teampref.cli.diversity.main
    assert train_oracle_main is sb3_teampref.cli.train_oracle.main
    assert evaluation_main is sb3_teampref.cli.evaluation.main
    import sb3_teampref.humans.diversity as diversity

    assert "flexibility_report" in dir(diversity)
    with pytest.raises(AttributeError, match="has no attribute 'flexibility_reprot'"):
        diversity.flexibility_reprot  # noqa: B018


def test_a_library_module_imports_the_cli_layer_only_when_a_moved_name_is_read():
    code = (
        "import sys, sb3_teampref.humans.diversity as d, sb3_teampref.humans.train_oracle, sb3_teampref.evaluation\n"
        "assert not [m for m in sys.modules if m.startswith('sb3_teampref.cli')], sorted(sys.modules)\n"
        "d.flexibility_report\n"
        "assert 'sb3_teampref.cli.diversity' in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
