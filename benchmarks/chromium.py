"""A real headless Chromium for the viewer's tests, its benchmark and its screenshots.

Debian's ``chromium`` package, driven by Playwright for Python with ``executable_path`` set to
it: Playwright's own browser download (``playwright install``) is never used. Set
``CONSISTNAV_CHROMIUM`` to another binary (or to a path that does not exist, to see the skip).

:func:`missing` says why the browser tests cannot run here (no Chromium, no Playwright), or
None; ``tests/conftest.py`` prints it as one loud line at the end of the run (the tests
import this module as ``tests/browser.py``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

#: Chromium's flags: headless, no sandbox (root in CI), nothing that reaches the network.
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
INSTALL = "apt-get install -y chromium"


def chromium_path() -> str | None:
    """The Chromium binary: ``$CONSISTNAV_CHROMIUM``, else ``chromium`` on PATH, else
    ``/usr/bin/chromium``; None when none exists."""
    env = os.environ.get("CONSISTNAV_CHROMIUM")
    if env:
        return env if Path(env).is_file() and os.access(env, os.X_OK) else None
    found = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").is_file() else None)
    return found


def missing() -> str | None:
    """Why the browser tests are skipped here, or None when they can run."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright for Python is not installed (pip install -e '.[test]')"
    if chromium_path() is None:
        where = os.environ.get("CONSISTNAV_CHROMIUM") or "PATH or /usr/bin/chromium"
        return f"no Chromium at {where} (as root: {INSTALL})"
    return None


def launch(playwright):
    """Launch the system Chromium through a started Playwright."""
    return playwright.chromium.launch(executable_path=chromium_path(), args=ARGS)
