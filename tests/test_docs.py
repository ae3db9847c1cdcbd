"""The documentation: the README as a front page, the Sphinx site's pages and its code blocks.

CI builds the site itself (``sphinx-build -W -b html docs docs/_build`` in ``.ci/run``); these
checks need no build: the README's size and links, the toctrees, the API reference's coverage
of ``sb3_teampref.__all__``, the domain pictures, and the cheap code blocks, run for real.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
README_LIMIT = 10_000

_LINK = re.compile(r"\]\(([^)\s]+)\)")
_HEADING = re.compile(r"^#{1,6} (.+)$", re.M)
_FENCE = re.compile(r"^```.*?^```", re.M | re.S)


def slug(title: str) -> str:
    """A heading's anchor as MyST (``myst_heading_anchors``) and GitHub make it."""
    title = title.replace("`", "").strip().lower().replace(" ", "-")
    return re.sub(r"[^\w\-]", "", title)


def anchors(page: Path) -> set[str]:
    return {slug(title) for title in _HEADING.findall(_FENCE.sub("", page.read_text()))}


def local_links(page: Path) -> list[tuple[Path, str]]:
    """The links of a markdown page to files of this repository, as (path, anchor)."""
    links = []
    for target in _LINK.findall(_FENCE.sub("", page.read_text())):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        links.append(((page.parent / path).resolve() if path else page, anchor))
    return links


def toctree_entries(page: Path) -> list[str]:
    """The entries of every ``{toctree}`` block of a MyST page."""
    entries = []
    for block in re.findall(r"```\{toctree\}\n(.*?)```", page.read_text(), re.S):
        entries += [line.strip() for line in block.splitlines() if line.strip() and not line.startswith(":")]
    return entries


def code_block(page: Path, after: str, lang: str = "python") -> str:
    """The first ``lang`` code block of ``page`` after the text ``after``."""
    text = page.read_text()
    start = text.index(after)
    match = re.compile(rf"^```{lang}\n(.*?)^```", re.M | re.S).search(text, start)
    assert match, f"no {lang} block after {after!r} in {page}"
    return match.group(1)


def test_the_readme_is_a_front_page_of_at_most_10000_characters():
    text = README.read_text()
    assert len(text) <= README_LIMIT, f"README.md has {len(text)} characters (limit {README_LIMIT})"
    for section in ("## Fresh machine: two commands", "## Quickstart", "## The paper's conditions", "## Documentation"):
        assert section in text
    assert re.search(r"!\[[^\]]*\]\([^)]+\.png\)", text), "the README shows a figure"


def test_every_local_link_of_the_readme_and_the_guide_resolves():
    pages = [README, *sorted(DOCS.glob("**/*.md"))]
    pages = [p for p in pages if "_build" not in p.parts]
    checked = 0
    for page in pages:
        for path, anchor in local_links(page):
            assert path.exists(), f"{page.relative_to(ROOT)} links to a missing {path}"
            if anchor and path.suffix == ".md":
                assert anchor in anchors(path), f"{page.relative_to(ROOT)}: no heading #{anchor} in {path.name}"
            checked += 1
    readme_docs = {path for path, _ in local_links(README) if DOCS in path.parents}
    assert len(readme_docs) >= 10, "the README links to the docs pages"
    assert checked > 30


def test_every_docs_page_is_in_a_toctree_and_every_entry_exists():
    entries = {}
    for index in (DOCS / "index.md", DOCS / "api" / "index.md"):
        for entry in toctree_entries(index):
            entries[(index.parent / entry).relative_to(DOCS).as_posix()] = index
    assert "guide/*" in entries, "a glob picks up guide pages added later"
    listed = [e for e in entries if "*" not in e]
    for entry in listed:
        assert any((DOCS / f"{entry}{suffix}").exists() for suffix in (".md", ".rst")), f"toctree entry {entry} has no page"
    unlisted = [p.stem for p in (DOCS / "guide").glob("*.md") if f"guide/{p.stem}" not in listed]
    assert unlisted, "at least one guide page is left to the glob (a glob matching nothing fails the -W build)"
    for page in (DOCS / "api").glob("*.rst"):
        assert f"api/{page.stem}" in listed, f"{page.name} is in no toctree"
    for page in ("installation", "conditions", "domains", "methods", "zoo", "reproducing", "labeling", "benchmarks"):
        assert f"guide/{page}" in listed, page
    assert (DOCS / "guide" / "deviations.md").exists() and (DOCS / "guide" / "reliability.md").exists()
    assert "changelog" in listed and "api/index" in listed


def test_the_api_reference_documents_every_public_name():
    import sb3_teampref

    documented: set[str] = set()
    for page in (DOCS / "api").glob("*.rst"):
        text = page.read_text()
        for module in re.findall(r"^\.\. automodule:: (\S+)$", text, re.M):
            documented |= set(getattr(importlib.import_module(module), "__all__", ()))
        documented |= {name.rsplit(".", 1)[-1] for name in re.findall(r"^\.\. auto(?:data|class|function):: (\S+)$", text, re.M)}
        documented |= set(re.findall(r"^\.\. py:data:: (\S+)$", text, re.M))
    missing = sorted(set(sb3_teampref.__all__) - documented - {"__version__"})
    assert not missing, f"not in the API reference: {missing}"
    index = (DOCS / "api" / "index.md").read_text()
    for name in set(sb3_teampref.__all__) - {"__version__"}:
        assert re.search(rf"`~[\w.]*\.{name}`", index), f"{name} is not in the API index's table"


def test_the_domains_page_shows_a_rendered_frame_of_every_domain():
    from sb3_teampref import team_env_ids

    page = (DOCS / "guide" / "domains.md").read_text()
    for env_id in team_env_ids():
        picture = DOCS / "_static" / "domains" / f"{env_id}.png"
        assert picture.exists(), f"{picture} is missing: MUJOCO_GL=egl python docs/render_domains.py --env {env_id}"
        assert f"_static/domains/{env_id}.png" in page, env_id
        assert picture.stat().st_size < 200_000


def test_the_docs_show_headless_chromium_screenshots_of_a_guide_and_an_api_page():
    shots = sorted((DOCS / "_static" / "screenshots").glob("*.png"))
    assert {"guide", "api", "labeling"} <= {p.stem.split("_")[0] for p in shots}, shots
    pages = {"labeling": "labeling.md"}  # a guide page's own screenshot; the docs' pages are the installation page's
    for shot in shots:
        page = (DOCS / "guide" / pages.get(shot.stem.split("_")[0], "installation.md")).read_text()
        assert f"_static/screenshots/{shot.name}" in page, shot.name
    assert (DOCS / "_static" / "screenshots" / "labeling.png").stat().st_size < 150_000  # docs/label_screenshot.py


def test_the_two_commands_are_the_same_in_the_readme_and_the_installation_page():
    def commands(text: str) -> list[str]:
        section = text[text.index("## Fresh machine: two commands") :]
        return re.findall(r"^```bash\n(.*?)\n```", section, re.M | re.S)[:2]

    readme = commands(README.read_text())
    assert len(readme) == 2 and "quickstart" in readme[0] and "pytest" in readme[1]
    assert commands((DOCS / "guide" / "installation.md").read_text()) == readme


def test_the_conditions_table_is_the_same_in_the_readme_and_the_conditions_page():
    def table(text: str) -> str:
        return re.search(r"^\| condition \| Python \|.*?\n(?!\|)", text, re.M | re.S).group(0)

    readme = table(README.read_text())
    assert readme == table((DOCS / "guide" / "conditions.md").read_text())
    from sb3_teampref.experiments.spec import CONDITIONS

    grid_names = [row.rsplit("|", 2)[-2].strip().strip("`") for row in readme.strip().splitlines()[2:]]
    assert sorted(grid_names) == sorted(CONDITIONS), "a row per grid condition"


def test_the_conditions_block_builds_each_condition():
    import torch

    torch.set_num_threads(1)
    from sb3_teampref import TeamPbrlSAC  # the block's import is the quickstart's

    block = code_block(DOCS / "guide" / "conditions.md", "The paper's conditions are arguments:")
    human = np.zeros(3, dtype=np.float32)
    namespace = {"TeamPbrlSAC": TeamPbrlSAC, "pi_1": lambda obs: human, "pi_2": lambda obs: human, "pi_3": lambda obs: human}
    lines = [line for line in block.splitlines() if line.startswith("TeamPbrlSAC(")]
    assert len(lines) == 6
    built = []
    for line in lines:  # one model at a time: each holds a 1M-step replay buffer
        model = eval(line.split("  #")[0], namespace)
        built.append((model.access_budget, model.method, getattr(model.teacher, "eps_mistake", None), model.env.num_envs))
        model.env.close()
        del model
    assert [b[0] for b in built[:2]] == [0.1, 0.0]
    assert built[4][1] == "rune" and built[5][2] == 0.2


def test_the_labeling_example_runs_and_writes_every_label(tmp_path, monkeypatch):
    import torch

    torch.set_num_threads(1)
    monkeypatch.chdir(tmp_path)
    block = code_block(DOCS / "guide" / "labeling.md", "An example:")
    namespace: dict = {}
    exec(compile(block, "docs/guide/labeling.md", "exec"), namespace)
    dataset = namespace["dataset"]
    assert len(dataset) == 10 and (tmp_path / "labels.npz").exists()
    assert set(dataset.session.tolist()) == {0, 1}
    speed = dataset.observations[..., 8].mean(axis=-1)
    assert np.array_equal(dataset.labels, (speed[:, 1] > speed[:, 0]).astype(np.float32))


def test_the_grid_run_table_lives_on_the_reproducing_page():
    text = (DOCS / "guide" / "reproducing.md").read_text()
    section = text[text.index("## The run on this machine: `figure4_cheetah_cpu`") :]
    assert re.search(r"^\| condition \|", section, re.M), "the run's table of results"
    assert "figure4_cheetah_cpu/figure4.png" in section
    assert "docs/guide/reproducing.md#the-run-on-this-machine-figure4_cheetah_cpu" in README.read_text()
