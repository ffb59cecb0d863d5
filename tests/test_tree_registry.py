"""The registry: py_trees' standard leaves, plugin discovery in behaviours/ folders, its problems."""

from __future__ import annotations

import sys
import textwrap

import py_trees
import pytest

from consistnav_bt import paths
from consistnav_bt.engine.tree.registry import STANDARD, Registry
from consistnav_bt.tree import compile_text, load_registry

LEAF = '''\
from py_trees.common import Status
from consistnav_bt.engine.behaviour import Leaf, Param


class {name}(Leaf):
    """{name}: a test leaf.

    Usage in YAML::

        - {name}: {{k: 2}}
    """

    PARAMS = {{"k": Param(int, 1, "a count", range=(0, 5))}}
    READS = ("/obs/step",)
    WRITES = ("/guard/k",)
    FORCES = (("Q_commit", "FAILOVER"),)

    def update(self):
        self.write("/guard/k", self.p.k)
        return Status.SUCCESS
'''


def folder(tmp_path, name="behaviours", **files):
    d = tmp_path / name
    d.mkdir(parents=True, exist_ok=True)
    for fname, text in files.items():
        (d / fname).write_text(textwrap.dedent(text))
    return d


def test_standard_leaves_are_built_in_with_their_constructor_args():
    reg = Registry.standard()
    expected = {"Success", "Failure", "Running", "Dummy", "Periodic", "SuccessEveryN", "TickCounter",
                "SetBlackboardVariable", "UnsetBlackboardVariable", "CheckBlackboardVariableExists",
                "WaitForBlackboardVariable", "CheckBlackboardVariableValue",
                "WaitForBlackboardVariableValue", "BlackboardToStatus"}
    assert expected == set(reg.names())
    assert set(reg.get("SetBlackboardVariable").params) == {"variable_name", "variable_value", "overwrite"}
    assert set(reg.get("CheckBlackboardVariableValue").params) == {"variable_name", "operator", "value"}
    assert set(reg.get("TickCounter").params) == {"duration", "completion_status"}
    assert reg.get("Periodic").params["n"].description


_MINIMAL = {"SetBlackboardVariable": {"variable_name": "/a/b", "variable_value": 1},
            "UnsetBlackboardVariable": {"key": "/a/b"},
            "CheckBlackboardVariableExists": {"variable_name": "/a/b"},
            "WaitForBlackboardVariable": {"variable_name": "/a/b"},
            "CheckBlackboardVariableValue": {"variable_name": "/a/b", "operator": "==", "value": 1},
            "WaitForBlackboardVariableValue": {"variable_name": "/a/b", "operator": "==", "value": 1},
            "BlackboardToStatus": {"variable_name": "/a/b"}}


@pytest.mark.parametrize("leaf", [lt.name for lt in STANDARD])
def test_each_standard_leaf_builds_the_py_trees_class(leaf):
    lt = Registry.standard().get(leaf)
    params = {k: p.default for k, p in lt.params.items() if k not in lt.required}
    params.update(_MINIMAL.get(leaf, {}))
    node = lt.build("n", params)
    assert isinstance(node, py_trees.behaviour.Behaviour) and node.name == "n"
    assert type(node).__name__ == leaf


def test_leaves_of_a_folder_are_registered_with_their_declarations(tmp_path):
    d = folder(tmp_path, **{"guards.py": LEAF.format(name="SpinGuard")})
    reg = load_registry(extra_dirs=[d], builtin=False)
    assert reg.problems == []
    lt = reg.get("SpinGuard")
    assert lt.reads == ("/obs/step",) and lt.writes == ("/guard/k",)
    assert lt.description == "SpinGuard: a test leaf."
    assert lt.origin.endswith("guards.py") and lt.line == 5
    ct = compile_text("version: 1\nname: t\nroot: {SpinGuard: {k: 3}}\n", registry=reg)
    assert ct.root.p.k == 3


def test_modules_load_under_a_private_name_not_behaviours(tmp_path):
    d = folder(tmp_path, **{"guards.py": LEAF.format(name="SpinGuard")})
    reg = load_registry(extra_dirs=[d], builtin=False)
    module = reg.get("SpinGuard").cls.__module__
    assert module.startswith("_consistnav_behaviours_") and module in sys.modules
    assert "behaviours" not in sys.modules or not hasattr(sys.modules["behaviours"], "SpinGuard")


def test_private_files_private_classes_abstract_and_imported_classes_are_skipped(tmp_path):
    d = folder(tmp_path, **{
        "_helpers.py": LEAF.format(name="Hidden"),
        "mixed.py": LEAF.format(name="Shown") + textwrap.dedent('''
            from consistnav_bt.engine.tree.builtins import StateGate   # imported: not registered here


            class _Private(Shown):
                pass


            class Base(Shown):
                ABSTRACT = True


            class Concrete(Base):   # ABSTRACT is read from the class's own body
                pass
            '''),
    })
    reg = load_registry(extra_dirs=[d], builtin=False)
    assert reg.problems == []
    custom = set(reg.names()) - {lt.name for lt in STANDARD}
    assert custom == {"Shown", "Concrete"}


def test_two_leaves_of_one_name_is_one_line_naming_both_files(tmp_path):
    a = folder(tmp_path, "a", **{"one.py": LEAF.format(name="Twin")})
    b = folder(tmp_path, "b", **{"two.py": LEAF.format(name="Twin")})
    reg = load_registry(extra_dirs=[a, b], builtin=False)
    assert [p.code for p in reg.problems] == ["duplicate-behaviour"]
    line = str(reg.problems[0])
    assert "\n" not in line and "one.py" in line and "two.py" in line
    assert reg.get("Twin").origin.endswith("one.py")  # the first one found stays


def test_a_module_that_fails_to_import_is_one_line_naming_the_file_and_exception(tmp_path):
    d = folder(tmp_path, **{"broken.py": "import os\nraise ValueError('no config')\n",
                            "typo.py": "def f(:\n",
                            "good.py": LEAF.format(name="Fine")})
    reg = load_registry(extra_dirs=[d], builtin=False)
    by_file = {p.file.rsplit("/", 1)[-1]: p for p in reg.problems}
    assert set(by_file) == {"broken.py", "typo.py"}
    assert by_file["broken.py"].code == "behaviour-import" and by_file["broken.py"].line == 2
    assert "ValueError: no config" in str(by_file["broken.py"])
    assert "SyntaxError" in str(by_file["typo.py"]) and by_file["typo.py"].line == 1
    assert all("\n" not in str(p) and "Traceback" not in str(p) for p in reg.problems)
    assert "Fine" in reg


def test_registry_problems_fail_compilation_with_the_tree_errors(tmp_path):
    from consistnav_bt.tree import TreeError
    d = folder(tmp_path, **{"broken.py": "raise ImportError('missing dependency')\n"})
    reg = load_registry(extra_dirs=[d], builtin=False)
    with pytest.raises(TreeError) as info:
        compile_text("version: 1\nname: t\nroot: Success\n", registry=reg)
    assert [x.code for x in info.value.diagnostics] == ["behaviour-import"]


@pytest.mark.parametrize("body, fragment", [
    ('READS = ("pose",)', "READS key 'pose' is not under"),
    ('WRITES = ("/nowhere/x",)', "WRITES key '/nowhere/x'"),
    ('FORCES = (("SEARCH", "DONE"),)', "FORCES target 'DONE'"),
    ('FORCES = (("Q_somewhere", "SEARCH"),)', "FORCES source 'Q_somewhere'"),
    ('PARAMS = {"k": Param(int, 99, "x", range=(0, 5))}', "default of param 'k' is invalid"),
    ('PARAMS = {"name": Param(str, "a", "x")}', "'name' is reserved"),
    ('PARAMS = {"k": 3}', "param 'k' is not a Param"),
])
def test_invalid_declarations_are_behaviour_spec_problems(tmp_path, body, fragment):
    src = textwrap.dedent(f'''\
        from py_trees.common import Status
        from consistnav_bt.engine.behaviour import Leaf, Param


        class Bad(Leaf):
            {body}

            def update(self):
                return Status.SUCCESS
        ''')
    d = folder(tmp_path, **{"bad.py": src})
    reg = load_registry(extra_dirs=[d], builtin=False)
    assert [p.code for p in reg.problems] == ["behaviour-spec"]
    assert fragment in reg.problems[0].message and reg.problems[0].line == 5
    assert "Bad" not in reg


def test_a_leaf_without_update_is_reported(tmp_path):
    d = folder(tmp_path, **{"lazy.py": "from consistnav_bt.engine.behaviour import Leaf\n\n\n"
                                       "class Lazy(Leaf):\n    pass\n"})
    reg = load_registry(extra_dirs=[d], builtin=False)
    assert reg.problems and "update" in reg.problems[0].message


def test_home_folder_adds_behaviours(tmp_path):
    home = tmp_path / "home"
    folder(home, **{"mine.py": LEAF.format(name="MyOwnLeaf")})
    paths.set_home(home)
    try:
        assert "MyOwnLeaf" in load_registry()
    finally:
        paths.set_home(None)
    assert "MyOwnLeaf" not in load_registry()


def test_changed_module_is_reloaded(tmp_path):
    d = folder(tmp_path, **{"m.py": LEAF.format(name="First")})
    assert "First" in load_registry(extra_dirs=[d], builtin=False)
    import os
    before = (d / "m.py").stat().st_mtime
    (d / "m.py").write_text(LEAF.format(name="Second"))
    later = before + 5  # a later mtime, whatever the file system's resolution
    os.utime(d / "m.py", (later, later))
    reg = load_registry(extra_dirs=[d], builtin=False)
    assert "Second" in reg and "First" not in reg
