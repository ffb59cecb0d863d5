"""The tree commands: validate, show, graph, schema; exit codes and no traceback, ever."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from consistnav_bt import cli, paths

EXAMPLES = paths.builtin("trees") / "examples"
STATE_MACHINE = EXAMPLES / "state_machine.yaml"


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err and "internal error" not in err
    return code, out, err


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_validate_ok_prints_file_ok(capsys):
    code, out, _ = run(capsys, "validate", str(EXAMPLES / "hello.yaml"), str(STATE_MACHINE))
    assert code == 0
    assert out.splitlines() == [f"{EXAMPLES / 'hello.yaml'}: ok", f"{STATE_MACHINE}: ok"]


def test_validate_resolves_files_in_the_trees_folder(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = run(capsys, "validate", "examples/hello.yaml")
    assert code == 0 and out.strip() == "examples/hello.yaml: ok"


def test_validate_prints_one_line_per_problem_and_exits_1(capsys, tmp_path):
    bad = write(tmp_path, "bad.yaml", """\
        version: 1
        name: bad
        root:
          sequence:
            - Sucess
            - Periodic: {n: 0}
        """)
    good = EXAMPLES / "hello.yaml"
    code, out, err = run(capsys, "validate", str(bad), str(good))
    assert code == 1
    assert err.splitlines() == [
        f"{bad}:5:7: error[unknown-node]: no behaviour named 'Sucess'; did you mean 'Success'?",
        f"{bad}:6:21: error[param-value]: Periodic.n: 0 is below the minimum 1"]
    assert out.splitlines() == [f"{good}: ok"]


def test_validate_set_overrides(capsys):
    assert run(capsys, "validate", str(STATE_MACHINE), "--set", "dwell=4")[0] == 0
    code, _, err = run(capsys, "validate", str(STATE_MACHINE), "--set", "dwel=4")
    assert code == 1 and err.startswith("<command line>: error[undefined-ref]: --set dwel=4")
    code, _, err = run(capsys, "validate", str(STATE_MACHINE), "--set", "dwell=-1")
    # the bad value reaches the subtree through $dwell: reported where it is used, saying where set
    assert code == 1 and "wait_then.yaml:14:33: error[param-value]" in err
    assert "from $ticks, set at" in err


def test_set_without_equals_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["validate", str(STATE_MACHINE), "--set", "dwell"])
    assert info.value.code == 2
    assert "expected NAME=VALUE" in capsys.readouterr().err


def test_missing_file_exits_1_with_one_line(capsys):
    code, _, err = run(capsys, "validate", "no/such/tree.yaml")
    assert code == 1 and err.strip() == "no/such/tree.yaml: error[file-not-found]: no such file: no/such/tree.yaml"


def test_show_unicode_and_dot(capsys, tmp_path):
    code, out, _ = run(capsys, "show", str(EXAMPLES / "hello.yaml"))
    assert code == 0 and out.splitlines()[0] == "[-] hello" and "--> Success" in out
    code, out, _ = run(capsys, "show", str(STATE_MACHINE), "--format", "dot")
    assert code == 0 and out.startswith("digraph")
    target = tmp_path / "t.dot"
    assert run(capsys, "show", str(STATE_MACHINE), "--format", "dot", "-o", str(target))[0] == 0
    assert target.read_text().startswith("digraph")


def test_show_of_a_bad_file_exits_1(capsys, tmp_path):
    bad = write(tmp_path, "b.yaml", "version: 1\nname: b\nroot: Nope\n")
    code, _, err = run(capsys, "show", str(bad))
    assert code == 1 and "error[unknown-node]" in err


def test_graph_text_and_dot(capsys):
    code, out, _ = run(capsys, "graph", str(STATE_MACHINE))
    assert code == 0 and "VERIFY -> FAILOVER   [transition to FAILOVER]" in out
    code, out, _ = run(capsys, "graph", str(STATE_MACHINE), "--format", "dot")
    assert code == 0 and out.startswith('digraph "state_machine"')


@pytest.mark.skipif(not __import__("shutil").which("dot"), reason="Graphviz not installed")
def test_png_outputs(capsys, tmp_path):
    for cmd in ("show", "graph"):
        out = tmp_path / f"{cmd}.png"
        assert run(capsys, cmd, str(STATE_MACHINE), "--format", "png", "-o", str(out))[0] == 0
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_png_without_dot_is_one_clear_line(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no dot on this PATH
    code, _, err = run(capsys, "graph", str(STATE_MACHINE), "--format", "png", "-o", str(tmp_path / "g.png"))
    assert code == 1
    assert err.strip().splitlines() == [
        "png output needs Graphviz's 'dot' program: install it with 'apt-get install graphviz', "
        "or use --format dot"]


def test_png_needs_an_output_file(capsys):
    code, _, err = run(capsys, "graph", str(STATE_MACHINE), "--format", "png")
    assert code == 2 and "needs -o OUT" in err


def test_schema_is_json_schema_2020_12_with_every_leaf(capsys):
    code, out, _ = run(capsys, "schema")
    assert code == 0
    schema = json.loads(out)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    forms = schema["$defs"]["node"]["anyOf"]
    keys = {k for f in forms for k in f.get("properties", {})}
    assert {"Periodic", "sequence", "retry", "subtree", "state", "transition"} <= keys
    periodic = next(f for f in forms if "Periodic" in f.get("properties", {}))
    assert "period" in json.dumps(periodic)  # param descriptions are there


def test_home_option_adds_behaviours(capsys, tmp_path):
    home = tmp_path / "home"
    (home / "behaviours").mkdir(parents=True)
    (home / "behaviours" / "mine.py").write_text(textwrap.dedent('''\
        from py_trees.common import Status
        from consistnav_bt.engine.behaviour import Leaf


        class HomeLeaf(Leaf):
            """A user's own leaf."""

            def update(self):
                return Status.SUCCESS
        '''))
    tree = write(tmp_path, "t.yaml", "version: 1\nname: t\nroot: HomeLeaf\n")
    try:
        assert run(capsys, "--home", str(home), "validate", str(tree))[0] == 0
    finally:
        paths.set_home(None)
    assert run(capsys, "validate", str(tree))[0] == 1


def test_subprocess_run_prints_no_traceback(tmp_path):
    bad = write(tmp_path, "b.yaml", "version: 1\nname: b\nroot: {sequence: [\n")
    exe = Path(sys.executable).with_name("consistnav-bt")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "consistnav_bt"]
    proc = subprocess.run([*cmd, "validate", str(bad), str(STATE_MACHINE)], capture_output=True,
                          text=True, env={**os.environ, "CONSISTNAV_DEBUG": ""}, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stdout + proc.stderr
    assert f"{bad}:4:1: error[yaml-syntax]" in proc.stderr
    assert proc.stdout.strip() == f"{STATE_MACHINE}: ok"
