"""The paper's claims as data: ``claims.yml`` (or a spec's ``claims`` file) read and checked whole, and deciding what
the report measures."""

import pytest
import yaml
from test_experiments import _fake_cell, tiny_spec

from sb3_teampref.experiments.claims import (
    CLAIMS_FILE,
    NEAR_OPTIMAL,
    ClaimsFileError,
    Comparison,
    evaluate_claims,
    load_claims,
)
from sb3_teampref.experiments.cli import main as experiment_main
from sb3_teampref.experiments.report import claims_markdown, collect_results
from sb3_teampref.experiments.spec import ExperimentSpecError, load_spec


def test_the_papers_claims_are_read_from_the_package_data():
    claims = load_claims()
    assert claims.source == CLAIMS_FILE and CLAIMS_FILE.name == "claims.yml" and CLAIMS_FILE.exists()
    assert [c.number for c in claims.claims] == [1, 2, 3, 4, 5]
    assert claims.paper_methods == ("pebble", "rune", "surf")
    one, _, three, four, five = claims.claims
    assert one.text == "Specified Orchestration beats Human Flexibility with 3 policies."
    assert one.comparisons == (Comparison("conditions", ("specified", "flexible"), pooled=True),)
    assert [c.kind for c in three.comparisons] == ["drop", "conditions", "conditions"]
    assert three.comparisons[1].requires == {"conditions": ("no_access", "specified")}
    assert four.envs == ("MAWalker-v0", "MAHopper-v0", "MAAnt-v0", "MASwimmer-v0") and not four.scoped
    assert [(c.groups, c.condition) for c in four.comparisons] == [
        (("rune", "surf"), "specified"),
        (("rune", "pebble"), "specified"),
    ]
    assert five.comparisons[0].threshold == NEAR_OPTIMAL == 0.9


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("\npaper_methods:", "\npaper_method:", "unknown key 'paper_method'; did you mean 'paper_methods'?"),
        ("    scoped: false", "    scopd: false", "claim 4: unknown key 'scopd'; did you mean 'scoped'?"),
        (
            "      - conditions: [specified, flexible]\n        pooled: true",
            "      - conditions: [specified, flexible]\n        poolled: true",
            "claim 1, comparison 1: unknown key 'poolled'; did you mean 'pooled'?",
        ),
        (
            "requires: {conditions: [partial_access]}",
            "requires: {condition: [partial_access]}",
            "claim 3, requires: unknown key 'condition'; did you mean 'conditions'?",
        ),
        ("      - at_least: 0.9", "      - at_lest: 0.9", "claim 5, comparison 1: a comparison has exactly one of the keys"),
        ("      - at_least: 0.9", "      - at_lest: 0.9", "unknown key 'at_lest'; did you mean 'at_least'?"),
        (
            "conditions: [specified, no_access]",
            "conditions: [specified, no_acess]",
            "claim 2, comparison 1: unknown condition 'no_acess'; did you mean 'no_access'?",
        ),
        (
            "methods: [rune, surf]",
            "methods: [rune, surff]",
            "claim 4, comparison 1: unknown method 'surff'; did you mean 'surf'?",
        ),
        ("MASwimmer-v0]", "MASwimer-v0]", "claim 4: unknown env 'MASwimer-v0'; did you mean 'MASwimmer-v0'?"),
        ("      - at_least: 0.9", "      - at_least: near", "claim 5, comparison 1: at_least='near' must be a number"),
    ],
)
def test_a_wrong_key_or_name_in_the_claims_file_is_named(tmp_path, old, new, message):
    text = CLAIMS_FILE.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "claims.yml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ClaimsFileError) as error:
        load_claims(path)
    assert message in str(error.value) and str(path) in str(error.value)


# ---------------------------------------------------------------------- a spec's claims key
_OURS = {
    "paper_methods": ["pebble"],
    "claims": [
        {"number": 7, "text": "Specified reaches 0.95.", "compare": [{"at_least": 0.95, "condition": "specified"}]},
        {"number": 8, "text": "No access beats specified.", "compare": [{"conditions": ["no_access", "specified"]}]},
    ],
}


def _two_condition_grid(tmp_path, finals=(5000, 2000), **overrides):
    """A spec of two conditions (written beside ``claims``, if given) and its finished fake cells,
    whose final returns are ``finals`` (specified, no_access) plus the seed."""
    path = tiny_spec(
        tmp_path,
        envs=["MAHalfCheetah-v0"],
        conditions=["specified", "no_access"],
        seeds=[0, 1, 2],
        n_timesteps=100_000,
        eval_freq=25_000,
        references=[],
        **overrides,
    )
    out = tmp_path / "out"
    for seed in range(3):
        for condition, final in zip(("specified", "no_access"), finals, strict=True):
            returns = [final / 2, final - 10 + seed, final + seed, final + 10 + seed]
            _fake_cell(out, f"MAHalfCheetah-v0/{condition}/pebble/seed_{seed}", returns, [25_000, 50_000, 75_000, 100_000])
    return path, out


def test_the_claims_file_decides_what_the_report_measures(tmp_path):
    """Two claims of a file of one's own, on fake cells: the report measures those, with their
    text and threshold, and the paper's file still gives claim 5 its threshold of 0.9."""
    spec_path, out = _two_condition_grid(tmp_path, finals=(900, 100))
    spec = load_spec(spec_path)
    band = {"MAHalfCheetah-v0": {"random_ai": {"mean": 0.0, "std": 1.0}, "expert_ai": {"mean": 1000.0, "std": 1.0}}}
    df = collect_results(spec, out)
    path = tmp_path / "claims.yml"
    path.write_text(yaml.safe_dump(_OURS))
    seven, eight = evaluate_claims(spec, df, band, path)
    assert (seven.number, seven.text, eight.number) == (7, "Specified reaches 0.95.", 8)
    assert {r.comparison for r in seven.rows} == {"pebble on MAHalfCheetah-v0: normalised score >= 0.95"}
    late = next(r for r in seven.rows if r.protocol == "evaluation" and r.reading == "late")
    assert late.effect.offset == 0.95 and late.effect.means[0] == pytest.approx(0.901)
    assert seven.verdict == "does not hold" and seven.ci_only["evaluation"]  # 3 seeds: min p 0.125, the CI decides
    assert {r.comparison for r in eight.rows} == {"pebble on MAHalfCheetah-v0: no_access - specified"}
    assert eight.verdict == "does not hold" and not eight.ci_only["evaluation"]  # 3 against 3: p 0.05
    text = claims_markdown(spec, df, band, path)
    assert "| 7 | Specified reaches 0.95. | **does not hold**† |" in text
    assert "| 8 | No access beats specified. | **does not hold** |" in text and "| 1 |" not in text
    paper = evaluate_claims(spec, df, band)
    assert [c.number for c in paper] == [1, 2, 3, 4, 5]
    assert {r.comparison for r in paper[4].rows} == {"pebble on MAHalfCheetah-v0: normalised score >= 0.9"}
    assert paper[1].verdict == "holds"  # claim 2: specified - no_access


def test_a_specs_claims_key_decides_what_experiment_report_measures(tmp_path):
    """``claims: ours.yml`` beside the spec: ``sb3-teampref experiment report`` measures that
    file's claims and not the paper's; the same grid without the key measures the paper's."""
    (tmp_path / "ours.yml").write_text(yaml.safe_dump(_OURS))
    path, out = _two_condition_grid(tmp_path, claims="ours.yml")
    spec = load_spec(path)
    assert spec.claims == str((tmp_path / "ours.yml").resolve()) and spec.to_dict()["claims"] == spec.claims
    experiment_main(["report", str(path), "--out", str(out), "--report-dir", str(tmp_path / "report")])
    text = (tmp_path / "report" / "claims.md").read_text()
    assert "| 7 | Specified reaches 0.95. |" in text and "| 8 | No access beats specified. | **does not hold** |" in text
    assert "| 1 |" not in text and "Human Flexibility" not in text
    # the same grid, the key left out: the paper's claims (the spec's record as before the key)
    paper_spec = tmp_path / "paper" / "tiny.yml"
    paper_spec.parent.mkdir()
    paper_spec.write_text(yaml.safe_dump({k: v for k, v in yaml.safe_load(path.read_text()).items() if k != "claims"}))
    assert load_spec(paper_spec).claims is None and "claims" not in load_spec(paper_spec).to_dict()
    experiment_main(["report", str(paper_spec), "--out", str(out), "--report-dir", str(tmp_path / "report_paper")])
    paper = (tmp_path / "report_paper" / "claims.md").read_text()
    assert "| 2 | No access falls below Specified Orchestration, for every method. |" in paper and "| 7 |" not in paper


@pytest.mark.parametrize(
    "claims, written, message",
    [
        ("our_claim.yml", None, "claims 'our_claim.yml': no claims file at"),
        ("our_claim.yml", None, "did you mean 'our_claims.yml'?"),
        ("our_claims.yml", {**_OURS, "paper_method": ["pebble"]}, "unknown key 'paper_method'; did you mean 'paper_methods'?"),
        (
            "our_claims.yml",
            {**_OURS, "claims": [{**_OURS["claims"][0], "compare": [{"at_least": 0.95, "condition": "specifed"}]}]},
            "claim 7, comparison 1: unknown condition 'specifed'; did you mean 'specified'?",
        ),
        ("our_claims.yml", "claims: [", "not YAML"),
    ],
)
def test_a_bad_claims_file_stops_the_spec_before_any_cell_starts(tmp_path, claims, written, message):
    shipped = yaml.safe_dump(written) if isinstance(written, dict) else written
    (tmp_path / "our_claims.yml").write_text(shipped if shipped is not None else yaml.safe_dump(_OURS))
    path, _ = _two_condition_grid(tmp_path, claims=claims)
    with pytest.raises(ExperimentSpecError) as error:
        load_spec(path)
    assert message in str(error.value) and str(path) in str(error.value)
    with pytest.raises(SystemExit) as stop:  # `experiment run` refuses it before building anything
        experiment_main(["run", str(path), "--out", str(tmp_path / "run_out"), "--workers", "0"])
    assert message in str(stop.value)
    assert not (tmp_path / "run_out").exists()


def test_a_loaded_spec_mapping_names_its_claims_file_by_its_path(tmp_path):
    (tmp_path / "ours.yml").write_text(yaml.safe_dump(_OURS))
    mapping = yaml.safe_load(tiny_spec(tmp_path).read_text())
    assert load_spec({**mapping, "claims": str(tmp_path / "ours.yml")}).claims == str((tmp_path / "ours.yml").resolve())
    with pytest.raises(ExperimentSpecError, match="claims=7 must be str"):
        load_spec({**mapping, "claims": 7})
