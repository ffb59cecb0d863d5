"""The command line's own inputs: output paths, ``--home``, usage errors (issue 8, item 8).

Each test is one input that used to end in "internal error" or in the wrong exit code.
Every command exits 0 when all is well, 1 on invalid input (one line naming the file, the
place and the fix) and 2 on a usage error.
"""

from __future__ import annotations

import pytest

from consistnav_bt.cli import main


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


def test_schema_into_a_folder_that_cannot_be_created(capsys):
    code, _, err = run(capsys, "schema", "-o", "/proc/x/s.json")
    assert code == 1
    assert one_line(err) == ("/proc/x/s.json: error[bad-out]: the folder /proc/x does not exist; "
                             "give -o a writable file path")


def test_schema_into_a_folder_path(capsys, tmp_path):
    code, _, err = run(capsys, "schema", "-o", str(tmp_path))
    assert code == 1
    assert one_line(err) == f"{tmp_path}: error[bad-out]: {tmp_path} is a folder, not a file; " \
                            "give -o a writable file path"


def test_schema_is_written_whole(capsys, tmp_path):
    out = tmp_path / "s.json"
    code, _, _ = run(capsys, "schema", "-o", str(out))
    assert code == 0 and out.read_text().startswith("{") and list(out.parent.iterdir()) == [out]


@pytest.mark.parametrize("command", ["show", "graph"])
def test_show_and_graph_into_an_unwritable_place(capsys, command):
    code, _, err = run(capsys, command, "trees/examples/hello.yaml", "--format", "dot",
                       "-o", "/proc/x/t.dot")
    assert code == 1 and one_line(err).startswith("/proc/x/t.dot: error[bad-out]: ")


def test_scenes_render_size_zero_is_a_usage_error(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:                  # argparse's exit 2
        main(["scenes", "render", "scenes/specs/studio.yaml", "-o", str(tmp_path / "f.png"),
              "--size", "0", "0"])
    assert exit_.value.code == 2
    assert "--size: width and height must be 16..2048, got 0" in capsys.readouterr().err


def test_scenes_render_into_proc(capsys):
    code, _, err = run(capsys, "scenes", "render", "scenes/specs/studio.yaml", "-o", "/proc/x.png")
    assert code == 1 and one_line(err).startswith("/proc/x.png: error[bad-out]: cannot write in /proc")


def test_home_that_does_not_exist(capsys, tmp_path):
    missing = tmp_path / "nowhere"
    code, _, err = run(capsys, "--home", str(missing), "validate", "trees/examples/hello.yaml")
    assert code == 1
    assert one_line(err) == (f"{missing}: error[bad-home]: --home: no such folder; give a folder "
                             "holding your behaviours/, trees/ or scenes/")


def test_home_that_is_a_file(capsys, tmp_path):
    f = tmp_path / "f.txt"
    f.write_text("x")
    code, _, err = run(capsys, "validate", "trees/examples/hello.yaml", "--home", str(f))
    assert code == 1 and "error[bad-home]: --home: not a folder" in one_line(err)


def test_consistnav_home_that_does_not_exist(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("CONSISTNAV_HOME", str(tmp_path / "nowhere"))
    code, _, err = run(capsys, "validate", "trees/examples/hello.yaml")
    assert code == 1 and "error[bad-home]: CONSISTNAV_HOME names no folder" in one_line(err)


def _home_with_tree(tmp_path):
    home = tmp_path / "home"
    (home / "trees").mkdir(parents=True)
    (home / "trees" / "mine.yaml").write_text("version: 1\nname: mine\nroot: Success\n")
    return home


@pytest.mark.parametrize("where", ["before", "after"])
def test_home_before_or_after_the_subcommand(capsys, tmp_path, where):
    home = _home_with_tree(tmp_path)
    argv = ["--home", str(home), "validate", "mine.yaml"] if where == "before" \
        else ["validate", "mine.yaml", "--home", str(home)]
    from consistnav_bt import paths
    try:
        code, out, err = run(capsys, *argv)
    finally:
        paths.set_home(None)
    assert code == 0, err
    assert out.strip() == "mine.yaml: ok"


def test_set_value_goes_through_the_bounded_reader(capsys):
    # a flow-style alias bomb fits on a command line; it is a usage error, not a hang
    bomb = "[&a [1,1,1,1,1,1,1,1,1,1], " + ", ".join(
        f"&{n} [{', '.join(['*' + p] * 10)}]" for p, n in zip("abcdefg", "bcdefgh")) + "]"
    with pytest.raises(SystemExit) as exit_:
        main(["validate", "trees/consistnav.yaml", "--set", f"k_s={bomb}"])
    assert exit_.value.code == 2
    assert "the value is not a YAML scalar or a short flat list" in capsys.readouterr().err
