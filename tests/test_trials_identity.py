"""The run identity's parts: stable labels, the package's files, canonical params."""

import enum
import os
from dataclasses import dataclass

from consistnav_bt import paths
from consistnav_bt.trials import identity


def test_labels_of_checkout_files_do_not_depend_on_the_working_directory(tmp_path, monkeypatch):
    root = paths.checkout_root()
    sub = root / "trees" / "subtrees" / "stability_guards.yaml"
    assert identity.label(sub) == "trees/subtrees/stability_guards.yaml"
    monkeypatch.chdir(tmp_path)
    assert identity.label(os.path.relpath(sub)) == "trees/subtrees/stability_guards.yaml"
    assert identity.label(root / "consistnav_bt" / "navstack.py") == "consistnav_bt/navstack.py"
    outside = tmp_path / "mine.yaml"
    assert identity.label("mine.yaml") == outside.resolve().as_posix()


def test_package_files_are_every_module_but_caches_and_content(tmp_path):
    pkg = tmp_path / "pkg"
    for rel in ("__init__.py", "a/b.py", "a/__pycache__/b.cpython-311.py",
                "_content/behaviours/leaf.py", "data.json"):
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text("x = 1\n")
    assert [p.relative_to(pkg).as_posix() for p in identity.package_files(pkg)] == \
        ["__init__.py", "a/b.py"]
    real = {p.name for p in identity.package_files()}
    assert {"navstack.py", "runner.py", "recorder.py", "compiler.py"} <= real


class Mode(enum.Enum):
    FAST = 1


@dataclass
class Box:
    w: float


class Opaque:
    pass


def test_canonical_values_are_the_same_in_every_process():
    value = {"mode": Mode.FAST, "box": Box(0.5), "set": {3, 1}, "nan": float("nan"),
             "thing": Opaque(), "tuple": (1, 2)}
    c = identity.canonical(value)
    assert c == {"mode": "Mode.FAST", "box": {"__type__": "Box", "w": 0.5}, "set": [1, 3],
                 "nan": "nan", "thing": c["thing"], "tuple": [1, 2]}
    assert " at 0x" not in c["thing"] and c["thing"] == identity.canonical(Opaque())


def test_the_hash_covers_every_hashed_part_and_not_the_paths_as_given():
    base = {k: {} for k in identity.HASHED}
    h = identity.run_hash(base)
    assert identity.run_hash({**base, "tree_path": "elsewhere/t.yaml"}) == h
    for key in identity.HASHED:
        assert identity.run_hash({**base, key: {"x": 1}}) != h, key
