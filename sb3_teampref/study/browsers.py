"""A real headless browser for a simulated participant: the study pages as a person uses them.

:func:`headless_chromium` starts Debian's ``chromium`` through its ``chromedriver`` with selenium
(the ``[web]`` extra) and yields a :class:`Chromium`, a thin :class:`Browser` over the driver:
what :func:`~sb3_teampref.study.labelling_simulate.simulate_labelling` asks of a browser
(:class:`~sb3_teampref.study.labelling_simulate.LabellingBrowser`), and a few more commands
(a script, a reload, a new tab) for the tests of the pages. ::

    with headless_chromium() as browser:
        simulate_labelling(browser, "labelling_example", "P01", "studies", answer)

The test suite drives Firefox through Marionette with another :class:`Browser` of its own
(``tests/test_web_teacher.py``).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["Browser", "BrowserNotFoundError", "Chromium", "headless_chromium"]


class BrowserNotFoundError(RuntimeError):
    """A browser or its driver that is not installed; the message names what is missing."""


class Browser:
    """A page in a real browser, as a person uses it, over a WebDriver-like ``driver``.

    selenium (Chromium) and Marionette (Firefox) share WebDriver's element commands
    (``find_element("id", ...)``, ``.text``, ``.click()``, ``.send_keys()``, ``execute_script``,
    ``refresh``); a subclass says how it opens a page and a tab.

    :param driver: the browser's driver (a selenium ``WebDriver``, a Marionette client).
    :param errors: the exceptions the driver raises while a page is between two loads or its
        server is gone (:meth:`until` waits through them).
    """

    #: The browser's name: ``"chromium"``, ``"firefox"``.
    name = ""

    def __init__(self, driver: Any, errors: tuple[type[BaseException], ...]) -> None:
        self.driver, self.errors = driver, errors

    def open(self, url: str) -> None:
        """Load ``url`` in the current tab.

        :param url: the page.
        """
        raise NotImplementedError

    def new_tab(self) -> None:
        """Open a new tab, make it current, close the old one."""
        raise NotImplementedError

    def element(self, element_id: str) -> Any:
        """The element ``element_id`` of the page (the driver's: ``.click()``, ``.is_enabled()``, ...).

        :param element_id: the element's ``id``.
        """
        return self.driver.find_element("id", element_id)

    def text(self, element_id: str) -> str:
        """The text of the element ``element_id``.

        :param element_id: the element's ``id``.
        """
        return self.element(element_id).text

    def body(self) -> Any:
        """The page's ``<body>``."""
        return self.driver.find_element("tag name", "body")

    def script(self, source: str) -> Any:
        """The value of ``source``, run in the page (``return ...`` gives it).

        :param source: JavaScript, a function's body.
        """
        return self.driver.execute_script(source)

    def reload(self) -> None:
        """Reload the page."""
        self.driver.refresh()

    def until(self, predicate: Callable[[], Any], what: str, seconds: float = 60.0) -> None:
        """Wait for ``predicate()`` to hold; the page may be between two loads meanwhile.

        :param predicate: read the page; true once it shows what is awaited.
        :param what: what is awaited, for the message.
        :param seconds: how long to wait.
        :raises TimeoutError: when ``predicate()`` does not hold within ``seconds``.
        """
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                if predicate():
                    return
            except self.errors:
                pass
            time.sleep(0.05)
        raise TimeoutError(f"timed out waiting for {what}")


class Chromium(Browser):
    """Chromium through selenium's ``WebDriver`` (made by :func:`headless_chromium`)."""

    name = "chromium"

    def open(self, url: str) -> None:
        self.driver.get(url)

    def new_tab(self) -> None:
        old = self.driver.current_window_handle
        self.driver.switch_to.new_window("tab")
        new = self.driver.current_window_handle
        self.driver.switch_to.window(old)
        self.driver.close()
        self.driver.switch_to.window(new)


@contextmanager
def headless_chromium(window_size: tuple[int, int] = (1000, 700)) -> Iterator[Chromium]:
    """Debian's ``chromium``, headless, through its ``chromedriver`` and selenium; quit at the end.

    :param window_size: the window's (width, height) in pixels.
    :return: a context manager that yields the :class:`Chromium`.
    :raises BrowserNotFoundError: when ``chromium`` or ``chromedriver`` is not on ``PATH``
        (Debian: ``apt install chromium chromium-driver``).
    :raises ImportError: when selenium is not installed (``pip install -e .[web]``).
    """
    binaries = {name: shutil.which(name) for name in ("chromium", "chromedriver")}
    missing = [name for name, path in binaries.items() if path is None]
    if missing:
        raise BrowserNotFoundError(
            f"headless Chromium needs Debian's chromium and chromium-driver: no {' and no '.join(missing)} on PATH "
            "(apt install chromium chromium-driver)"
        )
    try:
        from selenium import webdriver
        from selenium.common.exceptions import WebDriverException
        from selenium.webdriver.chrome.service import Service
    except ImportError as error:
        raise ImportError(f"headless Chromium needs selenium (pip install -e .[web]): {error}") from error

    options = webdriver.ChromeOptions()
    options.binary_location = binaries["chromium"]
    width, height = window_size
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={width},{height}"):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(executable_path=binaries["chromedriver"]), options=options)
    try:
        yield Chromium(driver, (WebDriverException,))
    finally:
        driver.quit()
