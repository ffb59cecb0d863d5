"""The viewer tests' Chromium: :mod:`benchmarks.chromium` (shared with the viewer's benchmark
and screenshot scripts), importable from the tests and ``conftest.py`` as ``browser``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.chromium import ARGS, INSTALL, chromium_path, launch, missing  # noqa: E402,F401
