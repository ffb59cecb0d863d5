"""The layers stay layers: import rules checked by parsing every module's imports (issue 9).

The package is grouped by layer (``docs/architecture.md``)::

    task, interfaces  <  algo  <  engine  <  stack  <  sim / trials / debug / viewer / interop  <  cli

- the algorithms (``algo/``) import only the standard library, numpy and ``task``;
- the vocabulary (``task.py``, ``interfaces.py``) imports only the standard library, numpy
  and ``task``;
- the engine imports no stack, simulator, trials, debug, viewer or interop module; the
  stack no simulator, trials, debug, viewer or interop module;
- nothing outside ``sim/`` imports ``consistnav_bt.sim`` but :data:`SIM_ALLOWLIST`;
- no source file of the package or of ``behaviours/`` is over 600 lines.

And what users import keeps working: each old path of the first release is the new module
itself, with a ``DeprecationWarning``, and a leaf written against the first release's docs
(``from consistnav_bt.behaviour import Leaf, Param``) still loads.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "consistnav_bt"

#: The modules outside sim/ that may import the simulator, and why.
SIM_ALLOWLIST = {
    "consistnav_bt/trials/episode.py": "the trial worker builds the pybullet world of an episode",
    "consistnav_bt/trials/plan.py": "episode planning builds the suite's scenes and samples episodes",
    "consistnav_bt/trials/suite.py": "a suite's scene params, protocol and files are checked by the scenes module",
    "consistnav_bt/trials/perception_cli.py": "perception dataset renders a suite's apartments for training",
    "consistnav_bt/trials/perception_eval.py": "perception eval renders the frames of a suite's episodes",
}

#: The deprecated paths of the first release and the module each one is now.
OLD_PATHS = {
    "consistnav_bt.behaviour": "consistnav_bt.engine.behaviour",
    "consistnav_bt.blackboard": "consistnav_bt.engine.blackboard",
    "consistnav_bt.loop": "consistnav_bt.engine.loop",
    "consistnav_bt.harness": "consistnav_bt.stack.harness",
    "consistnav_bt.navstack": "consistnav_bt.stack.navigation",
    "consistnav_bt.memory": "consistnav_bt.algo.memory",
    "consistnav_bt.executive": "consistnav_bt.algo.executive",
    "consistnav_bt.stability": "consistnav_bt.algo.stability",
    "consistnav_bt.states": "consistnav_bt.algo.states",
    "consistnav_bt.baseline": "consistnav_bt.algo.baseline",
}
DEPRECATED_FILES = {f"consistnav_bt/{m.rsplit('.', 1)[1]}.py" for m in OLD_PATHS} | {"consistnav_bt/sim/types.py"}

STDLIB = set(sys.stdlib_module_names)


def modules(root: Path = PACKAGE):
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel in DEPRECATED_FILES or "/static/" in rel:
            continue
        yield rel, path


def imports(path: Path) -> set[str]:
    """Every module name an ``import`` or ``from ... import`` of the file names (absolute)."""
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def in_layer(rel: str, *layers: str) -> bool:
    return any(rel.startswith(f"consistnav_bt/{layer}") for layer in layers)


def offenders(rule) -> list[str]:
    return [f"{rel}: {m}" for rel, path in modules() for m in sorted(imports(path)) if rule(rel, m)]


def _plain(m: str, *allowed: str) -> bool:
    top = m.split(".")[0]
    return top in STDLIB or top == "numpy" or any(m == a or m.startswith(a + ".") for a in allowed)


def test_the_algorithms_import_only_numpy_and_the_task():
    assert offenders(lambda rel, m: in_layer(rel, "algo/") and not _plain(
        m, "consistnav_bt.task", "consistnav_bt.algo")) == []


def test_the_vocabulary_imports_only_numpy_and_the_task():
    assert offenders(lambda rel, m: rel in ("consistnav_bt/task.py", "consistnav_bt/interfaces.py")
                     and not _plain(m, "consistnav_bt.task")) == []


def test_no_algorithm_imports_py_trees_pybullet_or_the_simulator():
    bad = ("py_trees", "pybullet", "consistnav_bt.sim")
    assert offenders(lambda rel, m: in_layer(rel, "algo/") and m.startswith(bad)) == []


UP_FROM_ENGINE = tuple(f"consistnav_bt.{x}" for x in ("stack", "sim", "trials", "debug", "viewer", "interop"))


def test_the_engine_imports_nothing_above_it():
    assert offenders(lambda rel, m: in_layer(rel, "engine/") and m.startswith(UP_FROM_ENGINE)) == []


def test_the_stack_imports_no_simulator_and_nothing_above_it():
    assert offenders(lambda rel, m: in_layer(rel, "stack/") and m.startswith(UP_FROM_ENGINE[1:])) == []


def test_only_the_allowlist_imports_the_simulator():
    found = offenders(lambda rel, m: not in_layer(rel, "sim/") and m.startswith("consistnav_bt.sim")
                      and rel not in SIM_ALLOWLIST)
    assert found == []
    behaviours = [f"{p.name}: {m}" for p in sorted((ROOT / "behaviours").glob("*.py"))
                  for m in imports(p) if m.startswith("consistnav_bt.sim")]
    assert behaviours == []


def test_the_allowlist_is_not_stale():
    for rel in SIM_ALLOWLIST:
        assert any(m.startswith("consistnav_bt.sim") for m in imports(ROOT / rel)), rel


def test_no_source_file_is_over_600_lines():
    files = [p for _, p in modules()] + sorted((ROOT / "behaviours").glob("*.py"))
    long = {p.relative_to(ROOT).as_posix(): n for p in files
            if (n := len(p.read_text().splitlines())) > 600}
    assert long == {}


# -- what users import keeps working ---------------------------------------------------------

def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-W", "always::DeprecationWarning", "-c", code],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("old", sorted(OLD_PATHS))
def test_an_old_path_is_the_new_module_with_a_deprecation_warning(old):
    new = OLD_PATHS[old]
    proc = _python(f"import importlib; a = importlib.import_module({old!r}); "
                   f"b = importlib.import_module({new!r}); print(a is b)")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True"
    assert "DeprecationWarning" in proc.stderr and f"{old} is deprecated" in proc.stderr


def test_sim_types_still_gives_the_vocabulary_with_a_warning():
    proc = _python("from consistnav_bt.sim.types import FORWARD, CameraSpec; "
                   "import consistnav_bt.task as t, consistnav_bt.interfaces as i; "
                   "print(FORWARD is t.FORWARD and CameraSpec is i.CameraSpec)")
    assert proc.returncode == 0 and proc.stdout.strip() == "True", proc.stderr
    assert "consistnav_bt.sim.types is deprecated" in proc.stderr


def test_the_old_stack_protocols_still_resolve_with_a_warning():
    proc = _python("from consistnav_bt.stack import NavStack, Frontier; "
                   "import consistnav_bt.interfaces as i; print(NavStack is i.NavStack and Frontier is i.Frontier)")
    assert proc.returncode == 0 and proc.stdout.strip() == "True", proc.stderr
    assert "consistnav_bt.stack.NavStack is deprecated" in proc.stderr


#: docs/behaviours.md's minimal leaf, as the first release taught it (the old import path).
FIRST_RELEASE_LEAF = '''
import py_trees
from consistnav_bt.behaviour import Leaf, Param


class TargetSeen(Leaf):
    """SUCCESS when a detection of the target category scored at least ``min_score``.

    Usage in YAML::

        - TargetSeen: {min_score: 0.5}
    """

    PARAMS = {"min_score": Param(float, 0.3, "lowest score that counts", range=(0.0, 1.0))}
    READS = ("/perception/detections", "/episode/target")

    def update(self):
        target = self.read("/episode/target")
        hits = [d for d in self.read("/perception/detections")
                if d.category == target and d.score >= self.p.min_score]
        return py_trees.common.Status.SUCCESS if hits else py_trees.common.Status.FAILURE
'''


def test_a_leaf_written_against_the_first_releases_docs_still_loads(tmp_path):
    home = tmp_path / "my_nav"
    (home / "behaviours").mkdir(parents=True)
    (home / "behaviours" / "target_seen.py").write_text(FIRST_RELEASE_LEAF)
    (home / "trees").mkdir()
    (home / "trees" / "seen.yaml").write_text(
        "version: 1\nname: seen\nroot:\n  sequence: [{TargetSeen: {min_score: 0.5}}, Success]\n")
    code = textwrap.dedent(f"""
        from consistnav_bt.cli import main
        from consistnav_bt.tree import compile_file, load_registry
        from consistnav_bt.leaves import blackboard, Detection
        reg = load_registry(extra_dirs=[{str(home / 'behaviours')!r}], builtin=False)
        assert not reg.problems, reg.problems
        ct = compile_file({str(home / 'trees' / 'seen.yaml')!r}, registry=reg)
        blackboard.reset({{"/episode/target": "chair",
                          "/perception/detections": [Detection("chair", 0.9, (0, 0, 1, 1))]}})
        ct.tree.tick()
        print(ct.root.children[0].status.name)
        raise SystemExit(main(["--home", {str(home)!r}, "validate", "seen.yaml"]))
    """)
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["SUCCESS", "seen.yaml: ok"]
    assert "consistnav_bt.behaviour is deprecated" in proc.stderr and "consistnav_bt.leaves" in proc.stderr
