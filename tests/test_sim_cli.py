"""``consistnav-bt scenes``: writes the pictures; bad input is one line and exit 1, never a traceback."""

from pathlib import Path

import pytest

from consistnav_bt.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_show_and_render_write_pngs(tmp_path, capsys):
    top = tmp_path / "top.png"
    code, out, _ = run(capsys, "scenes", "show", "studio", "-o", str(top))
    assert code == 0 and top.stat().st_size > 10_000 and "find" in out
    frame = tmp_path / "frame.png"
    code, _, _ = run(capsys, "scenes", "render", "studio", "--size", "64", "48", "-o", str(frame))
    assert code == 0 and frame.stat().st_size > 5_000
    assert top.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_suite_scene(tmp_path, capsys):
    suite = tmp_path / "s.yaml"
    suite.write_text("version: 1\nname: s\nscenes:\n  generator: apartment\n  seeds: [3, 4]\n"
                     "  params: {n_rooms: 2}\nepisodes_per_scene: 2\n")
    out = tmp_path / "a.png"
    code, text, _ = run(capsys, "scenes", "show", "--suite", str(suite), "--seed", "4", "--episode", "1",
                        "-o", str(out))
    assert code == 0 and out.exists() and "apartment-4" in text
    files = tmp_path / "f.yaml"
    files.write_text(f"version: 1\nname: f\nscenes:\n  files: [{ROOT / 'scenes/specs/two_room.yaml'}]\n")
    code, text, _ = run(capsys, "scenes", "show", "--suite", str(files), "-o", str(out))
    assert code == 0 and "two_room" in text


@pytest.mark.parametrize("argv, needle", [
    (["scenes", "show", "nosuch", "-o", "X/top.png"], "bad-out"),
    (["scenes", "show", "studio", "-o", "/nonexistent/dir/top.png"], "the folder /nonexistent/dir does not exist"),
    (["scenes", "show", "studio", "-o", "top.jpg"], ".png"),
    (["scenes", "render", "apartment:x", "-o", "f.png"], "integer"),
    (["scenes", "show", "studio", "--suite", "s.yaml", "-o", "f.png"], "not both"),
    (["scenes", "check", "BADSPEC"], "unknown-category"),
    (["scenes", "show", "--suite", "BADSUITE", "-o", "f.png"], "n_rooms"),
])
def test_bad_input_is_one_line(tmp_path, capsys, monkeypatch, argv, needle):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nrooms:\n  - {name: a, rect: [0, 0, 3, 3]}\nobjects:\n"
                   "  - {category: sofaa, center: [1, 1]}\n")
    suite = tmp_path / "suite.yaml"
    suite.write_text("scenes:\n  generator: apartment\n  seeds: [1]\n  params: {n_rooms: 99}\n")
    argv = [str(bad) if a == "BADSPEC" else str(suite) if a == "BADSUITE" else a for a in argv]
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    assert code == 1
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_check_and_list(capsys):
    code, out, _ = run(capsys, "scenes", "check", "corridor")
    assert code == 0 and "corridor: 0 rooms" in out and "hash" in out
    code, out, _ = run(capsys, "scenes", "list")
    assert code == 0 and {"studio", "two_room", "corridor"} <= set(out.split())
