"""The wheel holds what an installed package reads: every tracked file of the package (oracles,
web page, version) and every shipped hyperparameter file and experiment spec."""

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def tracked(*paths: str) -> set[str]:
    out = subprocess.run(["git", "ls-files", *paths], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_the_wheel_ships_every_package_file_spec_and_profile(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("sb3_teampref-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    data = next(n.split("/data/")[0] for n in names if ".data/data/" in n) + "/data/share/sb3_teampref/"

    package = tracked("sb3_teampref")
    assert {"sb3_teampref/version.txt", "sb3_teampref/humans/oracles/highwayovertakeright_seed0.npz"} <= package
    assert sorted(package - names) == []
    configs = tracked("zoo_configs")
    assert "zoo_configs/experiments/figure4_highway_cpu.yml" in configs
    assert sorted(c for c in configs if data + c not in names) == []
