"""A screenshot of the WebTeacher labelling page in headless Chromium, for the labelling guide.

Usage (Debian: ``apt install chromium chromium-driver``; selenium from the ``[web]`` extra)::

    MUJOCO_GL=egl python docs/label_screenshot.py   # writes docs/_static/screenshots/labeling.png

One query of MAWalker-v0 on a real :class:`~sb3_teampref.feedback.WebTeacher` (a temporary
folder, no training): on the left the walker oracle human with the expert's own AI half, on the
right the same human with a uniformly random AI agent, 50 steps each from step 200 of an episode
(seed 0). The page plays them at 0.5x, pauses, steps frame by frame to frame 13, and is taken: the
human's right leg orange, the AI agent's left leg purple, the legend, the replay controls and
the query timer. Stored as a 256-colour PNG, as ``docs/screenshots.py`` stores its pages.
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

DOCS = Path(__file__).parent
ENV_ID = "MAWalker-v0"


def walker_pairs(start: int = 200, steps: int = 50, seed: int = 0):
    """One pair of MAWalker-v0 segments, their scenes (``qpos``) recorded as a web teacher's env records them."""
    import gymnasium as gym

    from sb3_teampref import DOMAINS
    from sb3_teampref.data.preferences import SegmentPairs
    from sb3_teampref.humans.policies import MLPActorHuman, oracle_path

    domain = DOMAINS[ENV_ID]
    expert = MLPActorHuman(oracle_path(domain.oracles[0]))
    rng = np.random.default_rng(seed)
    rows = []
    for random_ai in (False, True):
        env = gym.make(domain.base_env_id)
        obs, _ = env.reset(seed=seed)
        qpos = []
        for t in range(start + steps):
            if t >= start:
                qpos.append(env.unwrapped.data.qpos.copy())
            action = expert.full_action(obs)
            if random_ai and t >= start:
                action[list(domain.agent_dims)] = rng.uniform(-1.0, 1.0, len(domain.agent_dims))
            obs, _, terminated, _, _ = env.step(action)
            if terminated:  # fallen: the rest of the segment stays where it fell
                qpos += [env.unwrapped.data.qpos.copy()] * (start + steps - 1 - t)
                break
        env.close()
        qpos = np.array(qpos[:steps])
        rows.append(np.concatenate([qpos, np.zeros((steps, 9))], axis=1))  # qpos, then the unused rest of a row
    render = np.stack(rows)[None]
    n = np.zeros((1, 2, steps))
    return SegmentPairs(n[..., None].repeat(17, -1), n[..., None].repeat(6, -1), n, np.zeros((1, 2, 2), int), 0, render)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DOCS / "_static" / "screenshots" / "labeling.png")
    parser.add_argument("--width", type=int, default=900)
    parser.add_argument("--height", type=int, default=740)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from PIL import Image
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.support.ui import WebDriverWait

    from sb3_teampref.feedback import WebTeacher

    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver_path):
        raise SystemExit("needs chromium and chromedriver on PATH (Debian: apt install chromium chromium-driver)")
    pairs = walker_pairs()
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--hide-scrollbars"):
        options.add_argument(argument)
    options.add_argument(f"--window-size={args.width},{args.height}")
    with tempfile.TemporaryDirectory() as folder:
        teacher = WebTeacher(labels_dir=folder, timeout=600)
        teacher.env_id = ENV_ID  # as attach() sets it
        labeller = threading.Thread(target=teacher.label, args=(pairs,), daemon=True)
        labeller.start()
        driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
        try:
            driver.get(teacher.url)
            body = driver.find_element("tag name", "body")
            WebDriverWait(driver, 300, poll_frequency=0.1).until(
                lambda d: body.get_attribute("data-query") == "0" and d.find_element("id", "btn-left").is_enabled()
            )
            driver.find_element("id", "speed-0.5").click()
            time.sleep(3.0)
            driver.find_element("id", "btn-play").click()
            frame = driver.execute_script("return Number(document.body.dataset.frame)")
            for _ in range((12 - frame) % 50):  # pause at frame 13, stepping one frame at a time
                driver.find_element("id", "btn-forward").click()
            time.sleep(0.3)
            shot = Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")
            args.out.parent.mkdir(parents=True, exist_ok=True)
            shot.quantize(colors=256).save(args.out, optimize=True)
            body.send_keys("1")
            labeller.join(60)
        finally:
            driver.quit()
            teacher.close()
    print(f"{args.out}: {shot.width}x{shot.height}, {args.out.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
