"""Make the shipped example of the labelling study: two SIMULATED participants in a real browser.

    python notebooks/data/labelling_example.py    # writes notebooks/data/labelling_example/

The shipped protocol ``labelling_example`` with 20 labels a participant (two sessions of 10, one
pair of the first asked again in the second) is run with ``sb3-teampref study run`` for P01
(specified) and P02 (flexible), one after the other. Each is driven through the consent, the
instructions and every query in headless Chromium
(:func:`sb3_teampref.study.browsers.headless_chromium`) by
:func:`sb3_teampref.study.labelling_simulate.simulate_labelling`, as in
``tests/test_labelling_study.py``: P01 answers by the true reward (the oracle teacher's label),
P02 Left or Right at random (seeded). The folder keeps what
``sb3-teampref study report`` reads (each participant's ``participant.json``, ``protocol.yml``,
``journal.jsonl``, ``evaluation.json`` and ``labels/``) and leaves out the models, checkpoints
and replay buffers. It is an example of what ``study run`` writes, not data about people.
Needs Debian's chromium and chromium-driver and selenium (``pip install -e .[web]``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

OUT = Path(__file__).parent / "labelling_example"
N_LABELS = 20
#: What ``study report`` reads of a participant's folder; the rest (models, checkpoints) is left out.
KEPT = ("participant.json", "protocol.yml", "journal.jsonl", "evaluation.json", "labels/answers.jsonl", "labels/session_*.npz")


def main() -> None:
    from sb3_teampref.feedback import OracleTeacher
    from sb3_teampref.study import headless_chromium, simulate_labelling, write_protocol

    if OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir()
    changes = {"hyperparams.max_labels": N_LABELS, "hyperparams.queries_per_session": N_LABELS // 2}
    path = write_protocol("labelling_example", OUT, changes)  # the shipped example with 20 labels
    runs = OUT / "runs"
    oracle, coin = OracleTeacher(), np.random.default_rng(7)
    answers = {"P01": lambda pair: oracle.label(pair)[0], "P02": lambda pair: float(coin.integers(2))}
    with headless_chromium() as browser:
        for pid, answer in answers.items():
            simulate_labelling(browser, path, pid, runs, answer)
    study = OUT / "labelling_example"
    for pid in answers:
        for pattern in KEPT:
            for file in (runs / "labelling_example" / pid).glob(pattern):
                target = study / pid / file.relative_to(runs / "labelling_example" / pid)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(file, target)
    shutil.rmtree(runs)
    print(f"{study}: {len(answers)} simulated participants, {N_LABELS} labels each")


if __name__ == "__main__":
    main()
