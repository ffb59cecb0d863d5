"""Shared test setup: hypothesis profiles.

``ci`` runs the fuzz tests with enough examples that together they exceed 2000 (``.ci/run``
exports ``HYPOTHESIS_PROFILE=ci``); ``dev``, the default, is a quick pass for the edit loop.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=900, deadline=None, derandomize=False,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large])
settings.register_profile(
    "dev", max_examples=120, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


#: The test files that drive Chromium (skipped, with one loud line, without it).
BROWSER_TESTS = ("test_viewer_browser", "test_viewer_live_browser")


#: The skip reason of the tests that need the EGL renderer (tests/test_renderer.py).
EGL_SKIP = "EGL renderer unavailable"


def _egl_skips(terminalreporter) -> list:
    return [r for r in terminalreporter.stats.get("skipped", [])
            if EGL_SKIP in str(getattr(r, "longrepr", ""))]


def pytest_terminal_summary(terminalreporter):
    """One loud line when the viewer's browser tests were skipped (no Chromium here), and
    one when the EGL renderer's were (no Mesa EGL here)."""
    egl_skipped = _egl_skips(terminalreporter)
    if egl_skipped:
        reason = str(egl_skipped[0].longrepr[-1]).split(f"{EGL_SKIP}: ", 1)[-1] \
            if isinstance(egl_skipped[0].longrepr, tuple) else "skipped"
        terminalreporter.write_line(
            f"EGL RENDERER TESTS SKIPPED ({len(egl_skipped)}): {reason}", red=True, bold=True)
    skipped = [r for r in terminalreporter.stats.get("skipped", [])
               if any(name in getattr(r, "nodeid", "") for name in BROWSER_TESTS)]
    if not skipped:
        return
    import browser

    reason = browser.missing() or "skipped"
    terminalreporter.write_line(
        f"VIEWER BROWSER TESTS SKIPPED ({len(skipped)}): {reason}", red=True, bold=True)
