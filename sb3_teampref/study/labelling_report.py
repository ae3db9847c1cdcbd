"""``study report`` of a labelling study: each participant's labelling metrics, per condition.

:func:`labelling_report` reads every enrolled participant's folder
(:mod:`~sb3_teampref.study.labelling_metrics`) and writes into ``<study folder>/report/``, in the
team study's layout (:mod:`~sb3_teampref.study.report`):

- ``participants.csv``: one row per participant, every metric;
- ``conditions.csv``: per condition, the participants and the finished runs, and the mean,
  standard deviation and median over its participants of each metric of
  :data:`~sb3_teampref.study.labelling_metrics.LABELLING_METRICS`;
- ``report.md`` (both tables), ``report.json`` (everything, ``null`` for a statistic with too
  few values) and the figure ``labelling_metrics.png`` (one panel per metric: a box per
  condition, a labelled dot per participant).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from sb3_teampref.data.atomic import atomic_write_text
from sb3_teampref.study.labelling_metrics import LABELLING_METRICS, LabellingMetrics, labelling_metrics
from sb3_teampref.study.labelling_protocol import LabellingProtocol
from sb3_teampref.study.report import (
    describe_metrics,
    markdown_table,
    metric_boxes,
    protocol_note,
    report_folder,
    write_csv,
    write_markdown,
)

__all__ = ["labelling_report"]


def labelling_report(protocol: LabellingProtocol, study_folder: str | os.PathLike, figures: bool = True) -> dict[str, Any]:
    """Compute and write the labelling study's report (see the module docstring), one row a
    participant, in the layout of the team study's :func:`~sb3_teampref.study.report.study_report`.

    :param protocol: the labelling study (its conditions, each participant's by its assignment).
    :param study_folder: ``ROOT/<study name>``: the participants' folders, each with its team's run.
    :param figures: whether to draw ``labelling_metrics.png`` (matplotlib).
    :return: what ``report.json`` holds.
    :raises FileNotFoundError: when nobody was enrolled there (:func:`~sb3_teampref.study.report.report_folder`).
    """
    participants, out = report_folder(study_folder)
    rows: list[LabellingMetrics] = []
    notes = []
    for p in participants:
        condition = p.order[0]
        rows.append(labelling_metrics(p.folder, p.id, condition))
        if note := protocol_note(p, protocol.sha256):
            notes.append(note)
        if not rows[-1].finished:
            notes.append(f"{p.id}: the run is not finished (no evaluation.json)")
    conditions = []
    for name in protocol.conditions:
        group = [m for m in rows if m.condition == name]
        row: dict[str, Any] = {"condition": name, "participants": len(group), "finished": sum(m.finished for m in group)}
        conditions.append(row | describe_metrics(group, LABELLING_METRICS))

    write_csv(out / "participants.csv", [m.as_dict() for m in rows])
    write_csv(out / "conditions.csv", conditions)
    report = {
        "study": protocol.name,
        "title": protocol.title,
        "kind": protocol.kind,
        "participants": [m.as_dict() for m in rows],
        "conditions": conditions,
        "notes": notes,
        "figures": [],
    }
    if figures:
        report["figures"] = _figures(protocol, rows, out)
    atomic_write_text(out / "report.json", json.dumps(report, indent=1, allow_nan=False) + "\n")
    participant_columns = [
        "participant",
        "condition",
        "labelled",
        "agreement",
        "oracle_ties",
        "response_time_mean",
        "response_time_median",
        "skip_rate",
        "equal_rate",
        "repeats",
        "consistency",
        "team_return_mean",
        "team_return_std",
    ]
    text = [
        f"# {protocol.title}: report\n",
        f"{len(rows)} participants enrolled ({', '.join(m.participant for m in rows)}); "
        f"{sum(m.finished for m in rows)} finished their run. Agreement is with the scripted oracle teacher "
        "(the larger true return; an exact tie is Equal) on the same pairs, skips left out.\n",
        "## Per participant\n",
        markdown_table([m.as_dict() for m in rows], participant_columns),
        "## Per condition (mean, sd over participants)\n",
        markdown_table(
            conditions,
            ["condition", "participants", "finished", *(f"{m}_{s}" for m in LABELLING_METRICS for s in ("mean", "sd"))],
        ),
    ]
    write_markdown(out / "report.md", text, notes, report["figures"])
    return report


def _figures(protocol: LabellingProtocol, rows: list[LabellingMetrics], out: Path) -> list[str]:
    names = list(protocol.conditions)
    fig, panels = metric_boxes(LABELLING_METRICS, rows, "condition", names, names, 3.2)
    import matplotlib.pyplot as plt  # after metric_boxes chose the Agg backend

    for ax, metric, _ in panels:
        for i, n in enumerate(names, 1):
            for m in rows:
                value = getattr(m, metric)
                if m.condition == n and value is not None:
                    ax.scatter([i], [value], s=12, color="k", zorder=3)
                    ax.annotate(m.participant, (i, value), xytext=(4, 0), textcoords="offset points", fontsize=6)
        if metric == "agreement":
            ax.axhline(0.5, color="0.6", lw=0.8, ls="--")  # chance
            ax.set_ylim(-0.05, 1.05)
    fig.suptitle(f"{protocol.title}: labelling metrics ({len(rows)} participants)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "labelling_metrics.png", dpi=110)
    plt.close(fig)
    return ["labelling_metrics.png"]
