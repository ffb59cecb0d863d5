"""The engine works from an installed wheel, not only from a checkout.

Build a wheel of the project, install it (``--no-deps``) into a scratch venv whose only way to
the dependencies is a ``.pth`` file pointing at this venv's site-packages (a path added by a
``.pth`` is not scanned for further ``.pth`` files, so the editable install of the checkout is
not seen: the wheel's copy is what imports). Then, from a temporary directory, validate the
shipped trees through the installed console script: the built-in ``behaviours/`` and ``trees/``
must travel inside the wheel.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from consistnav_bt import paths

ROOT = Path(__file__).resolve().parents[1]
SKIP = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info", "__pycache__",
                              ".pytest_cache", ".hypothesis", "runs", "out", "*.pyc")

pytestmark = pytest.mark.slow


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kw)


def _build_wheel(src: Path, dist: Path) -> Path:
    attempts = [[sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, src],
                [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                 "-w", dist, src]]
    errors = []
    for cmd in attempts:
        proc = _run(cmd)
        wheels = sorted(dist.glob("consistnav_bt-*.whl"))
        if proc.returncode == 0 and wheels:
            return wheels[-1]
        errors.append(proc.stderr[-2000:])
    pytest.fail("could not build a wheel:\n" + "\n---\n".join(errors))


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)  # build from a copy: never write into the checkout
    wheel = _build_wheel(src, tmp / "dist")
    venv = tmp / "venv"
    proc = _run([sys.executable, "-m", "venv", "--without-pip", venv])
    assert proc.returncode == 0, proc.stderr
    py = venv / "bin" / "python"
    proc = _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "-q", wheel])
    assert proc.returncode == 0, proc.stderr
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (site / "_consistnav_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "CONSISTNAV_HOME")}
    return {"venv": venv, "py": py, "work": work, "env": env, "wheel": wheel}


def test_the_wheel_is_what_imports(installed):
    proc = _run([installed["py"], "-c", "import consistnav_bt, consistnav_bt.paths as p; "
                 "print(consistnav_bt.__file__); print(p.checkout_root()); print(p.builtin('trees'))"],
                cwd=installed["work"], env=installed["env"])
    assert proc.returncode == 0, proc.stderr
    file, checkout, trees = proc.stdout.splitlines()
    assert Path(file).resolve().is_relative_to(installed["venv"].resolve())
    assert checkout == "None"
    assert Path(trees).is_dir(), (
        "the wheel carries no trees/ (consistnav_bt/_content/trees): pyproject.toml must list "
        "consistnav_bt._content.behaviours/.trees/.scenes as packages; [tool.setuptools.packages.find] "
        "cannot see packages that exist only as package-dir mappings")


def test_a_shipped_tree_validates_through_the_installed_console_script(installed):
    shipped = sorted(p.relative_to(paths.builtin("trees")).as_posix()
                     for p in paths.builtin("trees").rglob("*.yaml") if "subtrees" not in p.parts)
    exe = installed["venv"] / "bin" / "consistnav-bt"
    proc = _run([exe, "validate", *shipped], cwd=installed["work"], env=installed["env"])
    assert "Traceback" not in proc.stdout + proc.stderr
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [f"{s}: ok" for s in shipped]


def test_the_wheel_carries_the_viewer_script_and_style(installed, tmp_path):
    """``view`` from the installed wheel: its page inlines static/viewer.js and viewer.css,
    which only package-data puts in the wheel."""
    import py_trees

    from consistnav_bt.debug.recorder import SnapshotRecorder
    from consistnav_bt.engine import blackboard

    tree = py_trees.trees.BehaviourTree(py_trees.composites.Sequence("s", memory=False, children=[
        py_trees.behaviours.Success("a")]))
    blackboard.reset()
    snap = tmp_path / "t.snap.jsonl.gz"
    with SnapshotRecorder(snap, tree):
        tree.tick()
    exe = installed["venv"] / "bin" / "consistnav-bt"
    page = tmp_path / "t.html"
    proc = _run([exe, "view", snap, "-o", page], cwd=installed["work"], env=installed["env"])
    assert proc.returncode == 0, proc.stderr
    text = page.read_text(encoding="utf-8")
    assert "function Viewer(" in text and ".tree ul" in text and "sortEpisodes" not in text


def test_the_wheel_carries_the_learned_detectors_weights_and_card(installed):
    """The weights, card.json and MODEL_CARD.md travel as package data, and the installed
    copy passes its own hash check (no torch needed for the check)."""
    proc = _run([installed["py"], "-c",
                 "from consistnav_bt.stack.perception.learned.weights import SHIPPED, check_weights; "
                 "card = check_weights(); print(SHIPPED); print((SHIPPED / 'MODEL_CARD.md').is_file()); "
                 "print(sorted(card['files']))"], cwd=installed["work"], env=installed["env"])
    assert proc.returncode == 0, proc.stderr
    where, has_card, files = proc.stdout.splitlines()
    assert Path(where).resolve().is_relative_to(installed["venv"].resolve())
    assert has_card == "True" and files == "['detector', 'verifier']"


def test_the_sealed_suites_travel_in_the_wheel_and_its_commit_stamp_is_unknown(installed):
    code = ("from consistnav_bt.trials import load_suite\n"
            "from consistnav_bt.trials.commit import code_commit\n"
            "print(*[load_suite(n).episode_count for n in ('val', 'test', 'large')])\n"
            "print(code_commit())\n")
    proc = _run([installed["py"], "-c", code], cwd=installed["work"], env=installed["env"])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["100 300 102", "unknown"]   # no checkout, no commit
