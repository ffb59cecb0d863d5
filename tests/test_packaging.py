"""Packaging truth: what pyproject.toml promises is what installs (issue 8, item 9).

``requires-python`` must not promise an interpreter that a pinned dependency refuses: the
floor of our range has to satisfy every pinned package's own ``Requires-Python``, read from
the installed distributions' metadata (fast: no network, no build).
"""

from __future__ import annotations

import importlib.metadata as md
import re
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def pinned() -> list[Requirement]:
    project = PYPROJECT["project"]
    reqs = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        reqs += extra
    return [Requirement(r) for r in reqs]


def floor(spec: SpecifierSet) -> Version:
    """The lowest version a ``>=X.Y`` range admits."""
    lows = [Version(s.version) for s in spec if s.operator in (">=", "==", "~=")]
    assert lows, f"requires-python {spec} has no lower bound"
    return max(lows)


def test_every_dependency_is_pinned_exactly():
    for req in pinned():
        ops = {s.operator for s in req.specifier}
        assert ops == {"=="}, f"{req} is not pinned with =="


def test_requires_python_floor_satisfies_every_pinned_dependency():
    ours = SpecifierSet(PYPROJECT["project"]["requires-python"])
    low = floor(ours)
    for req in pinned():
        try:
            theirs = md.metadata(req.name).get("Requires-Python")
        except md.PackageNotFoundError:
            continue  # an extra that is not installed here (checked where it is)
        if theirs:
            assert SpecifierSet(theirs).contains(low), (
                f"{req.name} needs Python {theirs}, but pyproject.toml promises {ours}")


def test_this_interpreter_is_in_the_promised_range():
    ours = SpecifierSet(PYPROJECT["project"]["requires-python"])
    assert ours.contains(f"{sys.version_info.major}.{sys.version_info.minor}.{sys.version_info.micro}")


def test_readme_states_the_same_python():
    low = floor(SpecifierSet(PYPROJECT["project"]["requires-python"]))
    readme = (ROOT / "README.md").read_text()
    stated = re.findall(r"Python (\d+\.\d+)\+", readme)
    assert stated and all(Version(v) == low for v in stated), stated
