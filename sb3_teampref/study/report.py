"""``study report``: the study's metrics per treatment, its paired tests, its questionnaire table.

:func:`study_report` reads every enrolled participant's journal (:mod:`~sb3_teampref.study.metrics`)
and writes into ``<study folder>/report/``:

- ``games.csv``: one row per participant and game (the practice included), every metric;
- ``treatments.csv``: per treatment, the participants, task success and adaptation success
  (counts and rates), and the mean, standard deviation and median of Total Time, Active
  Session Time and the mean time to the next action (the paper's Table "User Study Time
  Metrics", with more);
- ``tests.csv``: for each timing metric, the paired test across the participants who finished
  both treatments: Student's paired t-test (:func:`scipy.stats.ttest_rel`, the paper's) and the
  Wilcoxon signed-rank test beside it (:func:`scipy.stats.wilcoxon`);
- ``questionnaire.csv``: per item, the mean, standard deviation (``ddof=1``) and median of the
  answers, in the layout of the paper's Table "User Study Descriptive Statistics for
  Evaluation" (evaluation factor, study sub-factor, question focus);
- ``report.md`` (the tables), ``report.json`` (everything, ``null`` for a statistic with too
  few values), and the figures ``time_metrics.png`` and ``questionnaire.png``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import statistics
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.study.metrics import TIME_METRICS, GameMetrics, participant_metrics, questionnaire_answers
from sb3_teampref.study.participants import Participant, enrolled
from sb3_teampref.study.protocol import StudyProtocol

__all__ = [
    "describe",
    "describe_metrics",
    "markdown_table",
    "metric_boxes",
    "paired_tests",
    "protocol_note",
    "report_folder",
    "study_report",
    "write_csv",
    "write_markdown",
]


def describe(values: list[float]) -> dict[str, float | int | None]:
    """``n``, mean, sample standard deviation and median (``None`` where too few values)."""
    values = [float(v) for v in values if v is not None]
    return {
        "n": len(values),
        "mean": statistics.fmean(values) if values else None,
        "sd": statistics.stdev(values) if len(values) >= 2 else None,
        "median": statistics.median(values) if values else None,
    }


def _finite(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def paired_tests(first: list[float], second: list[float]) -> dict[str, float | int | None]:
    """Student's paired t-test and the Wilcoxon signed-rank test of ``first`` against ``second``.

    :param first: one value per participant in the first treatment.
    :param second: the same participants' values in the second, in the same order.
    :return: ``n``, the mean difference (first less second), ``t``, ``t_p``, ``wilcoxon_w``,
        ``wilcoxon_p``; a statistic is ``None`` with fewer than two pairs, or when every
        difference is zero (the Wilcoxon test is then undefined).
    """
    from scipy import stats

    if len(first) != len(second):
        raise ValueError(f"paired values need the same participants, got {len(first)} and {len(second)}")
    result: dict[str, float | int | None] = {
        "n": len(first),
        "mean_difference": statistics.fmean(a - b for a, b in zip(first, second, strict=True)) if first else None,
        "t": None,
        "t_p": None,
        "wilcoxon_w": None,
        "wilcoxon_p": None,
    }
    if len(first) < 2:
        return result
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # zero variance: nan, reported as None
        warnings.simplefilter("ignore", UserWarning)  # Wilcoxon's small-sample notes
        t = stats.ttest_rel(first, second)
        result["t"], result["t_p"] = _finite(t.statistic), _finite(t.pvalue)
        if any(a != b for a, b in zip(first, second, strict=True)):
            w = stats.wilcoxon(first, second)
            result["wilcoxon_w"], result["wilcoxon_p"] = _finite(w.statistic), _finite(w.pvalue)
    return result


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write ``rows`` as a CSV file (atomically), its header the first row's keys.

    :param path: the file.
    :param rows: one dict a row, all with the first row's keys; none: an empty file.
    """
    if not rows:
        atomic_write_text(path, "")
        return
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.2g}" if abs(value) < 0.01 and value else f"{value:.2f}"
    return str(value)


def markdown_table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    """A Markdown table of ``rows``: ``-`` for ``None``, floats to two decimals (two significant
    digits below 0.01).

    :param rows: one dict a row, holding every column.
    :param columns: the keys to show, in order (the table's header).
    """
    head = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    return head + "".join("| " + " | ".join(_fmt(row[c]) for c in columns) + " |\n" for row in rows)


def report_folder(study_folder: str | os.PathLike) -> tuple[list[Participant], Path]:
    """A study's enrolled participants and its report folder ``<study folder>/report/`` (made
    when missing): where :func:`study_report` and
    :func:`~sb3_teampref.study.labelling_report.labelling_report` begin.

    :param study_folder: ``ROOT/<study name>``, holding the participants' folders.
    :raises FileNotFoundError: when nobody was enrolled there.
    """
    study_folder = Path(study_folder)
    participants = enrolled(study_folder)
    if not participants:
        raise FileNotFoundError(f"{study_folder}: no participant has been enrolled")
    out = study_folder / "report"
    out.mkdir(exist_ok=True)
    return participants, out


def protocol_note(participant: Participant, sha256: str) -> str | None:
    """A report's note when ``participant`` ran another version of the protocol, else ``None``.

    :param participant: an enrolled participant (their ``participant.json``).
    :param sha256: the protocol's ``sha256`` now.
    """
    recorded = json.loads((participant.folder / "participant.json").read_text()).get("protocol_sha256")
    if recorded == sha256:
        return None
    return f"{participant.id}: ran another version of the protocol (sha256 {str(recorded)[:12]})"


def describe_metrics(items: list[Any], metrics: Iterable[str]) -> dict[str, float | None]:
    """The mean, standard deviation and median of each metric over ``items`` (:func:`describe`),
    as ``{"<metric>_mean": ..., "<metric>_sd": ..., "<metric>_median": ...}``.

    :param items: objects with each metric as an attribute (``None``: no value).
    :param metrics: the attributes' names.
    """
    row: dict[str, float | None] = {}
    for metric in metrics:
        stats_ = describe([getattr(item, metric) for item in items])
        row.update({f"{metric}_{k}": v for k, v in stats_.items() if k != "n"})
    return row


def write_markdown(path: Path, text: list[str], notes: list[str], figures: list[str]) -> None:
    """Write a report's Markdown: its sections, then its notes and figures (when there are any).

    :param path: ``report.md``.
    :param text: the title and tables, one section a string.
    :param notes: one line a note.
    :param figures: the figures' file names, beside ``path``.
    """
    text = list(text)
    if notes:
        text += ["## Notes\n", "".join(f"- {n}\n" for n in notes)]
    if figures:
        text += ["## Figures\n", "".join(f"![{f}]({f})\n" for f in figures)]
    atomic_write_text(path, "\n".join(text))


def study_report(protocol: StudyProtocol, study_folder: str | os.PathLike, figures: bool = True) -> dict[str, Any]:
    """Compute and write the study's report (see the module docstring).

    :param protocol: the study (its treatments and questionnaire).
    :param study_folder: ``ROOT/<study name>``, holding the participants' folders.
    :param figures: whether to draw the PNG figures (matplotlib).
    :return: what ``report.json`` holds.
    :raises FileNotFoundError: when nobody was enrolled there.
    """
    participants, out = report_folder(study_folder)
    games: list[GameMetrics] = []
    answers: dict[str, dict[str, int]] = {}
    notes = []
    for p in participants:
        if not p.journal.is_file():
            notes.append(f"{p.id}: no journal (enrolled, never opened the page)")
            continue
        games += participant_metrics(p.journal, p.id)
        given = questionnaire_answers(p.journal)
        if given is None:
            notes.append(f"{p.id}: no questionnaire answers")
        else:
            answers[p.id] = given
        if note := protocol_note(p, protocol.sha256):
            notes.append(note)
    by = {(g.participant, g.game): g for g in games}

    treatments = []
    for t in protocol.treatments:
        played = [g for g in games if g.game == t.name]
        row: dict[str, Any] = {
            "treatment": t.name,
            "title": t.title,
            "participants": len(played),
            "finished": sum(g.finished for g in played),
            "task_success": sum(g.task_success for g in played),
            "task_success_rate": sum(g.task_success for g in played) / len(played) if played else None,
            "adaptation_success": sum(g.adaptation_success for g in played),
            "adaptation_success_rate": sum(g.adaptation_success for g in played) / len(played) if played else None,
        }
        treatments.append(row | describe_metrics(played, TIME_METRICS))

    first, second = (t.name for t in protocol.treatments)
    tests = []
    for metric, label in TIME_METRICS.items():
        pairs = [
            (getattr(by[p.id, first], metric), getattr(by[p.id, second], metric))
            for p in participants
            if (p.id, first) in by and (p.id, second) in by and by[p.id, first].finished and by[p.id, second].finished
        ]
        pairs = [(a, b) for a, b in pairs if a is not None and b is not None]
        tested = paired_tests([a for a, _ in pairs], [b for _, b in pairs])
        tests.append({"metric": metric, "name": label, "first": first, "second": second, **tested})

    questionnaire = []
    for q in protocol.questionnaire:
        stats_ = describe([a[q.id] for a in answers.values() if q.id in a])
        questionnaire.append(
            {"id": q.id, "factor": q.factor, "subfactor": q.subfactor, "focus": q.focus, "scale": f"{q.scale.low}-{q.scale.high}"}
            | stats_
        )

    write_csv(out / "games.csv", [g.as_dict() for g in games])
    write_csv(out / "treatments.csv", treatments)
    write_csv(out / "tests.csv", tests)
    write_csv(out / "questionnaire.csv", questionnaire)
    report = {
        "study": protocol.name,
        "title": protocol.title,
        "participants": [p.id for p in participants],
        "answered": sorted(answers),
        "games": [g.as_dict() for g in games],
        "treatments": treatments,
        "tests": tests,
        "questionnaire": questionnaire,
        "notes": notes,
        "figures": [],
    }
    if figures:
        report["figures"] = _figures(protocol, games, answers, out)
    atomic_write_text(out / "report.json", json.dumps(report, indent=1, allow_nan=False) + "\n")
    time_columns = [f"{m}_{s}" for m in TIME_METRICS for s in ("mean", "sd")]
    text = [
        f"# {protocol.title}: report\n",
        f"{len(participants)} participants enrolled ({', '.join(p.id for p in participants)}); "
        f"{len(answers)} answered the questionnaire. Case 1 is {protocol.treatments[0].title}, "
        f"Case 2 {protocol.treatments[1].title}.\n",
        "## Per treatment\n",
        markdown_table(treatments, ["title", "participants", "task_success_rate", "adaptation_success_rate", *time_columns]),
        f"## Paired tests ({first} against {second})\n",
        markdown_table(tests, ["name", "n", "mean_difference", "t", "t_p", "wilcoxon_w", "wilcoxon_p"]),
        "## Questionnaire (Case 1 at 1, Case 2 at 7 on the relative items; frustration 1-5 per case)\n",
        markdown_table(questionnaire, ["factor", "subfactor", "focus", "mean", "sd", "median"]),
    ]
    write_markdown(out / "report.md", text, notes, report["figures"])
    return report


def metric_boxes(
    metrics: Mapping[str, str], items: list[Any], group: str, names: list[str], ticks: list[str], panel_width: float
) -> tuple[Any, list[tuple[Any, str, list[list[float]]]]]:
    """A matplotlib figure of one panel per metric, in each a box per group of ``items``.

    :param metrics: the metrics' attribute names and their panels' titles.
    :param items: objects with each metric as an attribute (``None``: no value) and ``group``.
    :param group: the attribute naming an item's group (``"game"``, ``"condition"``).
    :param names: the groups, in the panels' order.
    :param ticks: the boxes' labels, one a group.
    :param panel_width: each panel's width in inches.
    :return: the figure and, per panel, its axes, its metric and its boxes' values (one list a group).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(metrics), figsize=(panel_width * len(metrics), 3.6))
    panels = []
    for ax, (metric, label) in zip(axes, metrics.items(), strict=True):
        values = [[v for item in items if getattr(item, group) == n and (v := getattr(item, metric)) is not None] for n in names]
        ax.boxplot(values, showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), ticks, fontsize=7)
        ax.set_title(label, fontsize=9)
        panels.append((ax, metric, values))
    return fig, panels


def _figures(protocol: StudyProtocol, games: list[GameMetrics], answers: dict[str, dict[str, int]], out: Path) -> list[str]:
    names = [t.name for t in protocol.treatments]
    fig, panels = metric_boxes(TIME_METRICS, games, "game", names, [t.title for t in protocol.treatments], 4)
    import matplotlib.pyplot as plt  # after metric_boxes chose the Agg backend

    for ax, _, data in panels:
        for i, values in enumerate(data, 1):
            ax.scatter([i] * len(values), values, s=12, color="k", zorder=3)
    fig.tight_layout()
    fig.savefig(out / "time_metrics.png", dpi=110)
    plt.close(fig)

    questions = protocol.questionnaire
    fig, ax = plt.subplots(figsize=(10, 4.2))
    data = [[a[q.id] for a in answers.values() if q.id in a] for q in questions]
    ax.boxplot(data, showmeans=True)
    ax.set_xticks(range(1, len(questions) + 1), [q.id.replace("frustration_", "f_") for q in questions], rotation=60, fontsize=7)
    ax.axvline(len([q for q in questions if q.treatment is None]) + 0.5, color="0.6", lw=0.8)
    ax.set_ylabel("answer (relative 1-7 left, frustration 1-5 right)")
    ax.set_title(f"{protocol.title}: questionnaire ({len(answers)} participants)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "questionnaire.png", dpi=110)
    plt.close(fig)
    return ["time_metrics.png", "questionnaire.png"]
