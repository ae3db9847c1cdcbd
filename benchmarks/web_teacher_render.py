"""Benchmark: how long a WebTeacher session takes to draw its frames, on this machine.

For each domain (MAHalfCheetah-v0, MAHighwayRight-v0) a real ``TeamPbrlSAC`` with a
:class:`~sb3_teampref.feedback.WebTeacher` trains to its first feedback session: 14 queries of
50-step segments (the MuJoCo schedule of the paper's Table 6; MA Highway's own is 25 x 30), so
28 segments, 1 400 frames. The teacher draws them from the stored scenes and encodes one JPEG
strip per segment; the benchmark reads its ``last_first_query_seconds`` (until the page can
show the first query) and ``last_render_seconds`` (all of them), and splits the second into
drawing and JPEG encoding by doing both again on the session's own queries. The session is
answered by a thread that skips every query through the page's API (or, with
``--screenshot``, by clicks in headless Chromium, after a screenshot of the first query).
Training runs on one torch thread; the machine's load average is stored with the numbers.

Usage::

    python benchmarks/web_teacher_render.py      # writes benchmarks/results/web_teacher_render.{json,png}
    python benchmarks/web_teacher_render.py --screenshot page.png   # the docs' screenshot: docs/label_screenshot.py
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
ENVS = ("MAHalfCheetah-v0", "MAHighwayRight-v0")


def answer_all(teacher, screenshot: Path | None) -> None:
    """Answer the open session: skip each query through the API, or click in Chromium."""
    if screenshot is None:
        while True:
            with urllib.request.urlopen(f"http://127.0.0.1:{teacher.port}/api/state?token={teacher.token}") as r:
                state = json.loads(r.read())
            if state["status"] == "closed":
                return
            if state["status"] == "open" and state["next"] is not None:
                body = json.dumps({"session": state["session"], "query": state["next"], "label": "skip"}).encode()
                request = urllib.request.Request(
                    f"http://127.0.0.1:{teacher.port}/api/label",
                    data=body,
                    headers={"X-Token": teacher.token, "Content-Type": "application/json"},
                )
                urllib.request.urlopen(request).read()
            else:
                time.sleep(0.05)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=760,690"):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(executable_path=shutil.which("chromedriver")), options=options)
    try:
        driver.get(teacher.url)
        wait = WebDriverWait(driver, 600, poll_frequency=0.05)
        buttons = ("btn-left", "btn-right", "btn-equal", "btn-skip")
        for query in range(1000):
            wait.until(
                lambda d, q=query: (
                    d.find_element(By.ID, "progress").text.startswith("Session")
                    or (
                        d.find_element(By.TAG_NAME, "body").get_attribute("data-query") == str(q)
                        and d.find_element(By.ID, "btn-left").is_enabled()
                    )
                )
            )
            if driver.find_element(By.ID, "progress").text.startswith("Session"):
                return
            if query == 0:
                time.sleep(1.2)  # the animations run a while: a frame from the middle of the segments
                import io

                from PIL import Image

                screenshot.parent.mkdir(parents=True, exist_ok=True)
                shot = Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")
                shot.quantize(colors=256).save(screenshot, optimize=True)  # as docs/screenshots.py stores its pages
                print(f"wrote {screenshot}: {shot.width}x{shot.height}")
            driver.find_element(By.ID, buttons[query % 4]).click()
    finally:
        driver.quit()


def measure(env_id: str, queries: int, segment_length: int, screenshot: Path | None) -> dict:
    import numpy as np

    from sb3_teampref.envs.replay import make_render_env, make_scene_replay
    from sb3_teampref.feedback import WebTeacher
    from sb3_teampref.zoo.run_builder import build_run

    captured = {}

    class Timed(WebTeacher):
        def label(self, pairs):
            captured["pairs"] = pairs
            return super().label(pairs)

    with tempfile.TemporaryDirectory() as folder:
        teacher = Timed(labels_dir=folder)
        schedule = {
            "learning_starts": 200,
            "unsupervised_steps": 0,
            "segment_length": segment_length,
            "queries_per_session": queries,
            "max_labels": queries,
            "feedback_freq": 10**6,
            "reward_epochs": 1,
            "reset_critic_updates": 1,
            "buffer_size": 1000,
        }
        model = build_run(env_id, None, "pebble", 0, profile=None, overrides=schedule, teacher=teacher)
        helper = threading.Thread(target=answer_all, args=(teacher, screenshot), daemon=True)
        helper.start()
        model.learn(201)
        helper.join(60)
        teacher.close()
        # Drawing and encoding apart, on the session's own queries.
        pairs = captured["pairs"]
        replay = make_scene_replay(make_render_env(env_id))
        replay.draw_segment(pairs.render_states[0, 0, :1])  # the off-screen context is made once per process
        clock = time.perf_counter()
        frames = [replay.draw_segment(pairs.render_states[i, side]) for i in range(len(pairs)) for side in (0, 1)]
        draw = time.perf_counter() - clock
        clock = time.perf_counter()
        strips = [teacher._encode(f) for f in frames]
        encode = time.perf_counter() - clock
        replay.env.close()
    n_frames = int(sum(len(f) for f in frames))
    return {
        "env": env_id,
        "queries": queries,
        "segment_length": segment_length,
        "frames": n_frames,
        "frame_size": list(frames[0].shape[1:3][::-1]),
        "session_first_query_seconds": teacher.last_first_query_seconds,
        "session_render_seconds": teacher.last_render_seconds,
        "draw_seconds": draw,
        "encode_seconds": encode,
        "ms_per_frame_draw": 1000 * draw / n_frames,
        "ms_per_frame_encode": 1000 * encode / n_frames,
        "strip_kib_mean": float(np.mean([len(s) for s in strips]) / 1024),
    }


def plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["env"] for r in rows]
    fig, ax = plt.subplots(figsize=(8.5, 2.8))
    draw = [r["draw_seconds"] for r in rows]
    encode = [r["encode_seconds"] for r in rows]
    ax.barh(names, draw, label="draw (replay)")
    ax.barh(names, encode, left=draw, label="JPEG encode")
    for i, r in enumerate(rows):
        ax.plot(r["session_render_seconds"], i, "kx", label="whole session, in training" if i == 0 else None)
        ax.plot(r["session_first_query_seconds"], i, "k|", ms=14, label="first query ready" if i == 0 else None)
    ax.set_xlabel(f"seconds for {rows[0]['queries']} queries of {rows[0]['segment_length']} steps (2 segments each)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(RESULTS / "web_teacher_render.png", dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--queries", type=int, default=14)
    parser.add_argument("--segment-length", type=int, default=50)
    parser.add_argument("--screenshot", type=Path, help="also write a screenshot of the page (MAHalfCheetah-v0's first query)")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("MUJOCO_GL", "egl")
    rows = []
    for env_id in ENVS:
        shot = args.screenshot if env_id == ENVS[0] else None
        rows.append(measure(env_id, args.queries, args.segment_length, shot))
        print(json.dumps(rows[-1]), flush=True)
    result = {"load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count(), "runs": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "web_teacher_render.json").write_text(json.dumps(result, indent=2) + "\n")
    plot(rows)
    print("| env | frames | first query (s) | all queries (s) | draw ms/frame | encode ms/frame |\n|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['env']} | {r['frames']} | {r['session_first_query_seconds']:.2f} | {r['session_render_seconds']:.1f} "
            f"| {r['ms_per_frame_draw']:.1f} | {r['ms_per_frame_encode']:.1f} |"
        )


if __name__ == "__main__":
    main()
