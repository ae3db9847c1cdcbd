"""Screenshots of the built docs in headless Chromium, for the installation page.

Usage (after ``sphinx-build -W -b html docs docs/_build``; Debian: ``apt install chromium``)::

    python docs/screenshots.py   # writes docs/_static/screenshots/{guide_domains,api_algorithms}.png

Each page is taken at ``--width`` x ``--height`` pixels and stored as a 256-colour PNG.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

DOCS = Path(__file__).parent
#: screenshot name -> built page
PAGES = {"guide_domains": "guide/domains.html", "api_algorithms": "api/algorithms.html"}


def screenshot(page: Path, out: Path, width: int, height: int, chromium: str) -> None:
    """Take ``page`` (a built HTML file) in headless Chromium and write it to ``out``."""
    from PIL import Image

    if not page.exists():
        raise FileNotFoundError(f"{page} is not built: run sphinx-build -W -b html docs docs/_build first")
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "shot.png"
        command = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
        command += [f"--window-size={width},{height}", f"--screenshot={raw}", page.resolve().as_uri()]
        subprocess.run(command, check=True, capture_output=True, timeout=120)
        Image.open(raw).convert("RGB").quantize(colors=256).save(out, optimize=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", type=Path, default=DOCS / "_build")
    parser.add_argument("--out", type=Path, default=DOCS / "_static" / "screenshots")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=1500)
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if chromium is None:
        raise SystemExit("no chromium, chromium-browser or google-chrome on PATH")
    args.out.mkdir(parents=True, exist_ok=True)
    for name, page in PAGES.items():
        out = args.out / f"{name}.png"
        screenshot(args.build / page, out, args.width, args.height, chromium)
        print(f"{out}: {out.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
