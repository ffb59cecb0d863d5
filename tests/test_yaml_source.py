"""The one positioned YAML reader: bounded (bytes, nodes after aliases, depth), regular files only,
every problem a diagnostic at its place, never a hang, a MemoryError or a RecursionError."""

from __future__ import annotations

import os
import re
import textwrap
import tracemalloc

import pytest

from consistnav_bt import cli
from consistnav_bt.diagnostics import DiagnosticError, DiagnosticInputError, Diagnostics
from consistnav_bt.errors import ConsistNavError, InputError
from consistnav_bt.tree import TreeError, compile_text
from consistnav_bt.yaml_source import (MAX_BYTES, MAX_DEPTH, MAX_NODES, SPEC_CODES, Map,
                                       PositionedReader, Seq, describe, parse, quote, read_source)

ONE_LINE = re.compile(r"^[^\s:][^:]*:\d+:\d+: error\[[a-z-]+\]: .+$")

#: The issue's kind of "billion laughs": 9 levels of 9 aliases, 342 bytes, 9**9 scalars.
BOMB = "".join(
    f"{name}: &{name} [{','.join([prev] * 9)}]\n"
    for name, prev in zip("abcdefghi", ['"lol"'] + [f"*{c}" for c in "abcdefgh"]))


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err and "internal error" not in err
    return code, out, err


def test_the_bomb_is_the_issues_kind():
    assert len(BOMB.encode()) < 360 and BOMB.count("*") == 72


def test_alias_bomb_stops_at_the_node_limit_where_it_is_passed():
    diags = Diagnostics()
    reader = PositionedReader("bomb.yaml", diags)
    tracemalloc.start()
    try:
        assert reader.read(BOMB) is None
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert reader.nodes == MAX_NODES + 1  # counted while expanding: it stopped at the limit
    assert peak < 100 * 2**20              # tens of MB, not the GBs of the full expansion
    (d,) = list(diags)
    # f: [*e, ...] is where the count passes 100,000 (a..e expand to 74,702 nodes; each *e to 66,430)
    assert (d.file, d.line, d.col, d.code) == ("bomb.yaml", 6, 8, "yaml-too-large")
    assert f"more than {MAX_NODES} YAML nodes" in d.message and "limit" in d.message


def test_validate_of_an_alias_bomb_is_one_line(capsys, tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BOMB)
    code, _, err = run(capsys, "validate", str(bomb))
    assert code == 1
    assert err.splitlines() == [f"{bomb}:6:8: error[yaml-too-large]: the file expands to more than "
                                f"{MAX_NODES} YAML nodes (aliases that multiply?); the limit is {MAX_NODES}"]


def test_aliases_below_the_limit_are_legitimate_yaml():
    ct = compile_text(textwrap.dedent("""\
        version: 1
        name: t
        root:
          sequence:
            - &twice {sequence: [Success, Success]}
            - *twice
            - *twice
        """))
    assert [len(c.children) for c in ct.root.children] == [2, 2, 2]


def test_the_node_limit_is_a_parameter_and_counts_alias_uses():
    text = "a: &a [x, x]\nb: &b [*a, *a]\nc: [*b, *b]\n"
    ok = PositionedReader("t.yaml", Diagnostics())
    # the map, 3 keys, a: 3 nodes, b: 1 + 2 x 3, c: 1 + 2 x 7 (every alias use counts)
    assert isinstance(ok.read(text), Map) and ok.nodes == 29
    diags = Diagnostics()
    small = PositionedReader("t.yaml", diags, max_nodes=28)
    assert small.read(text) is None and small.nodes == 29
    assert [(d.line, d.col, d.code) for d in diags] == [(3, 9, "yaml-too-large")]  # the second *b


@pytest.mark.parametrize("text", ["[" * 5000, "- " * 5000 + "x", "a:\n" + "".join(
    "  " * i + "b:\n" for i in range(1, 400))])
def test_deep_nesting_is_a_diagnostic_not_a_recursion_error(text):
    diags = Diagnostics()
    assert parse(text, "deep.yaml", diags) is None
    (d,) = list(diags)
    assert d.code == "yaml-too-large" and f"more than {MAX_DEPTH} levels" in d.message and d.line >= 1


def test_aliases_that_nest_deeper_than_the_limit_stop_too():
    chain = "a0: &a0 [x]\n" + "".join(f"a{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 300))
    diags = Diagnostics()
    assert parse(chain, "chain.yaml", diags) is None
    (d,) = list(diags)
    assert d.code == "yaml-too-large" and "levels deep" in d.message
    # a99 (line 100) nests 101 deep (the map, its list, 99 expanded lists): at its alias use
    assert (d.line, d.col) == (MAX_DEPTH, 12)


def test_other_file_kinds_keep_their_codes():
    diags = Diagnostics()
    parse("a: 1\na: 2\nb: [unclosed\n", "s.yaml", diags, codes=SPEC_CODES)
    assert [d.code for d in diags] == ["yaml"]
    diags = Diagnostics()
    parse("a: 1\na: 2\n", "s.yaml", diags, codes=SPEC_CODES)
    assert [(d.line, d.code) for d in diags] == [(2, "duplicate-key")]


# -- files ------------------------------------------------------------------------------------

@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_a_character_device_is_refused_without_reading_it(capsys):
    diags = Diagnostics()
    assert read_source("/dev/zero", "/dev/zero", diags, what="tree file") is None
    (d,) = list(diags)
    assert d.code == "file-not-found" and "character device" in d.message
    code, _, err = run(capsys, "validate", "/dev/zero")
    assert code == 1 and err.splitlines() == [
        "/dev/zero: error[file-not-found]: /dev/zero is a character device, not a tree file; "
        "only regular files are read"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_is_refused_without_opening_it(tmp_path, capsys):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # opening it for reading would wait for a writer forever
    diags = Diagnostics()
    assert read_source(fifo, str(fifo), diags) is None
    assert [d.code for d in diags] == ["file-not-found"] and "FIFO" in next(iter(diags)).message
    code, _, err = run(capsys, "scenes", "check", str(fifo))
    assert code == 1 and err.splitlines() == [
        f"{fifo}: error[no-file]: {fifo} is a named pipe (FIFO), not a scene spec; only regular files are read"]


def test_a_directory_is_refused(tmp_path):
    diags = Diagnostics()
    assert read_source(tmp_path, "d", diags, "bad-suite") is None
    assert [(d.code, d.line) for d in diags] == [("bad-suite", 0)] and "directory" in next(iter(diags)).message


def test_a_file_over_the_size_cap_is_refused_with_the_cap(tmp_path, capsys):
    big = tmp_path / "big.yaml"
    big.write_text("a: " + "x" * (2 * MAX_BYTES) + "\n")
    diags = Diagnostics()
    assert read_source(big, "big.yaml", diags) is None
    (d,) = list(diags)
    assert (d.line, d.col, d.code) == (1, MAX_BYTES + 1, "yaml-too-large")
    assert "1 MB" in d.message and "2.0 MB" in d.message
    code, _, err = run(capsys, "validate", str(big))
    assert code == 1 and len(err.splitlines()) == 1 and "error[yaml-too-large]" in err and "1 MB" in err


def test_a_file_at_the_cap_is_read(tmp_path):
    p = tmp_path / "ok.yaml"
    p.write_bytes(b"a: " + b"x" * (MAX_BYTES - 4) + b"\n")
    assert len(p.read_bytes()) == MAX_BYTES
    assert read_source(p, "ok.yaml", Diagnostics()) is not None


def test_bytes_that_are_not_utf8_are_placed(tmp_path):
    p = tmp_path / "latin.yaml"
    p.write_bytes(b"a: 1\nname: caf\xe9\n")
    diags = Diagnostics()
    assert read_source(p, "latin.yaml", diags) is None
    assert [(d.line, d.col, d.code) for d in diags] == [(2, 10, "yaml-syntax")]
    assert "0xe9" in next(iter(diags)).message


# -- messages ---------------------------------------------------------------------------------

def test_quote_gives_at_most_one_short_line():
    text = "lorem ipsum " * 100 + "\nsecond line\n"
    q = quote(text)
    assert "\n" not in q and len(q) < 100 and q.endswith(f"({len(text)} characters)")
    assert quote("chair") == "'chair'"
    assert describe(Seq([], 1, 1)) == "a list"


def test_a_subtree_that_is_a_text_file_quotes_at_most_a_line(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text(("lorem ipsum dolor sit amet " * 5 + "\n") * 10)
    tree = tmp_path / "t.yaml"
    tree.write_text("version: 1\nname: t\nsubtrees: {g: notes.txt}\nroot: {subtree: g}\n")
    code, _, err = run(capsys, "validate", str(tree))
    assert code == 1
    (line,) = err.splitlines()
    assert line.startswith(f"{tmp_path / 'notes.txt'}:1:1: error[bad-structure]: a tree file is a mapping")
    message = line.split(": ", 2)[2]
    assert len(message) < 160 and "characters)" in message  # was the whole 1.3 KB file


# -- the error types --------------------------------------------------------------------------

def test_diagnostic_errors_report_every_line_and_stay_input_errors():
    diags = Diagnostics(DiagnosticInputError)
    diags.add("s.yaml", 3, 5, "bad-suite", "first")
    diags.add("s.yaml", 9, 1, "bad-suite", "second")
    diags.add("s.yaml", 3, 5, "bad-suite", "first")  # a duplicate is kept once
    with pytest.raises(InputError) as info:
        diags.raise_if_errors()
    e = info.value
    assert isinstance(e, DiagnosticError) and isinstance(e, ConsistNavError)
    assert str(e).splitlines() == ["s.yaml:3:5: error[bad-suite]: first", "s.yaml:9:1: error[bad-suite]: second"]
    assert (e.file, e.line, e.col, e.code, e.message) == ("s.yaml", 3, 5, "bad-suite", "first")
    assert all(ONE_LINE.match(line) for line in str(e).splitlines())


def test_tree_errors_are_diagnostic_errors():
    with pytest.raises(DiagnosticError) as info:
        compile_text("version: 1\nname: t\nroot: Sucess\n", "t.yaml")
    assert isinstance(info.value, TreeError)


def test_the_base_modules_import_only_the_standard_library_pyyaml_and_each_other():
    import ast
    import sys
    from pathlib import Path

    package = Path(cli.__file__).parent
    allowed = {"consistnav_bt.errors", "consistnav_bt.diagnostics", "yaml", "__future__"}
    for name in ("diagnostics.py", "yaml_source.py", "errors.py"):
        tree = ast.parse((package / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            else:
                continue
            for mod in mods:
                top = mod.split(".")[0]
                assert mod in allowed or top == "yaml" or top in sys.stdlib_module_names, (name, mod)
