"""Screenshots of the team cooperation study's six pages in headless Chromium, for its guide page.

Usage (Debian: ``apt install chromium chromium-driver``; selenium from the ``[web]`` extra)::

    python docs/study_screenshots.py   # writes docs/_static/study/{1_welcome,...,6_questionnaire}.png

A scripted participant walks the shipped protocol ``team_cooperation`` on a real study server
(a temporary folder): it ticks the consent, plays the second demo, tries the practice, reads the
adaptive case's instructions, plays it with the adaptive person, plays the rigid case pressing
the highlighted action, and fills in the questionnaire. Each page is taken once, as a 256-colour PNG.
"""

from __future__ import annotations

import argparse
import io
import shutil
import tempfile
import time
from pathlib import Path

DOCS = Path(__file__).parent
#: screenshot name -> what it shows
SHOTS = {
    "1_welcome": "page 1, the welcome and consent",
    "2_instructions": "page 2, the task, the controls and the legend",
    "3_demos": "page 3, a demo replay drawn from the env",
    "4_practice": "page 4, the practice game",
    "5_adaptive_instructions": "page 5, the adaptive case's instructions",
    "5_rigid_game": "page 5, the rigid case with the suggested action highlighted",
    "6_questionnaire": "page 6, the questionnaire",
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DOCS / "_static" / "study")
    parser.add_argument("--width", type=int, default=1100)
    args = parser.parse_args(argv)
    from PIL import Image
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.keys import Keys

    from sb3_teampref.envs.kitchen import ReactivePerson, TeamKitchenEnv
    from sb3_teampref.study import StudyServer, enroll, load_protocol

    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver_path):
        raise SystemExit("needs chromium and chromedriver on PATH (Debian: apt install chromium chromium-driver)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for argument in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        f"--window-size={args.width},900",
    ):
        options.add_argument(argument)
    args.out.mkdir(parents=True, exist_ok=True)
    protocol = load_protocol("team_cooperation")
    keys = [Keys.ARROW_UP, Keys.ARROW_DOWN, Keys.ARROW_LEFT, Keys.ARROW_RIGHT, "q", Keys.SPACE]
    with tempfile.TemporaryDirectory() as tmp:
        participant = enroll(protocol, "P01", tmp)  # the first participant: the adaptive case first
        driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
        try:
            with StudyServer(protocol, participant) as server:

                def data(name: str) -> str:
                    return driver.execute_script(f"return document.body.dataset.{name} || ''")

                def until(predicate, what: str) -> None:
                    deadline = time.monotonic() + 60
                    while not predicate():
                        if time.monotonic() > deadline:
                            raise SystemExit(f"timed out waiting for {what}")
                        time.sleep(0.05)

                def shot(name: str) -> None:
                    height = driver.execute_script("return document.documentElement.scrollHeight")
                    driver.set_window_size(args.width, min(max(height + 140, 600), 2800))
                    time.sleep(0.3)
                    image = Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")
                    image.quantize(colors=256).save(args.out / f"{name}.png", optimize=True)
                    driver.set_window_size(args.width, 900)
                    print(f"{args.out / name}.png: {SHOTS[name]}")

                def click(element_id: str) -> None:
                    driver.find_element("id", element_id).click()

                def on(page: str) -> None:
                    until(lambda: data("page") == page, f"page {page}")

                def play(name: str, person, follow: bool, stop_at: int | None = None) -> None:
                    treatment = protocol.treatment(name)
                    mirror = TeamKitchenEnv(protocol.layout, helper=treatment.helper)
                    mirror.reset(seed=treatment.seed)
                    body = driver.find_element("tag name", "body")
                    until(lambda: data("status") == "play" and data("game") == name, f"game {name}")
                    while data("status") == "play":
                        step = data("step")
                        if stop_at is not None and int(step) == stop_at:
                            return
                        suggested = data("suggested")
                        action = int(suggested) if follow and suggested else person.act(mirror)
                        body.send_keys(keys[action])
                        mirror.step(action)
                        until(lambda step=step: data("step") != step or data("status") != "play", f"step {step}")

                driver.get(server.url)
                on("welcome")
                click("consent")
                shot("1_welcome")
                click("btn-welcome")
                on("instructions")
                shot("2_instructions")
                click("btn-instructions")
                on("demos")
                click("demo-1")
                until(lambda: driver.execute_script("return +document.getElementById('demo-canvas').dataset.frame >= 12"), "demo")
                shot("3_demos")
                click("btn-demos")
                on("practice")
                click("btn-start")
                until(lambda: data("status") == "play", "the practice")
                body = driver.find_element("tag name", "body")
                for key in (Keys.ARROW_RIGHT, Keys.ARROW_UP, Keys.SPACE):
                    step = data("step")
                    body.send_keys(key)
                    until(lambda step=step: data("step") != step, "a practice step")
                shot("4_practice")
                click("btn-end-practice")
                until(lambda: data("game") == "adaptive", "the adaptive case")
                shot("5_adaptive_instructions")
                click("btn-start")
                play("adaptive", ReactivePerson(adapt=True), follow=False)
                click("btn-game-next")
                until(lambda: data("game") == "rigid", "the rigid case")
                click("btn-start")
                play("rigid", None, follow=True, stop_at=9)  # mid-game: the highlight on the next action
                shot("5_rigid_game")
                play("rigid", None, follow=True)
                click("btn-game-next")
                on("questionnaire")
                for i, q in enumerate(protocol.questionnaire):
                    click(f"q-{q.id}-{(i % (q.scale.high - q.scale.low + 1)) + q.scale.low}")
                shot("6_questionnaire")
                click("btn-answers")
                on("done")
        finally:
            driver.quit()


if __name__ == "__main__":
    main()
