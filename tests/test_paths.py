"""Content folders resolve in a checkout and honour --home / CONSISTNAV_HOME."""

from __future__ import annotations

from consistnav_bt import paths


def test_builtin_folders_are_the_checkout_folders():
    root = paths.checkout_root()
    assert root is not None and paths.builtin("trees") == root / "trees"


def test_home_from_environment_and_override(tmp_path, monkeypatch):
    (tmp_path / "behaviours").mkdir()
    monkeypatch.setenv("CONSISTNAV_HOME", str(tmp_path))
    assert paths.search_path("behaviours")[-1] == tmp_path / "behaviours"
    other = tmp_path / "other"
    (other / "trees").mkdir(parents=True)
    paths.set_home(other)
    try:
        assert paths.search_path("trees")[-1] == other / "trees"
        assert paths.search_path("behaviours") == [paths.builtin("behaviours")]
    finally:
        paths.set_home(None)


def test_resolve_finds_a_content_file_from_anywhere(tmp_path, monkeypatch):
    (tmp_path / "trees").mkdir()
    (tmp_path / "trees" / "mine.yaml").write_text("version: 1\n")
    monkeypatch.chdir(tmp_path.parent)
    paths.set_home(tmp_path)
    try:
        assert paths.resolve("trees", "mine.yaml") == tmp_path / "trees" / "mine.yaml"
        assert paths.resolve("trees", "trees/mine.yaml") == tmp_path / "trees" / "mine.yaml"
    finally:
        paths.set_home(None)


def test_find_suite_takes_a_name_a_file_name_or_a_path(tmp_path):
    smoke = paths.builtin("scenes") / "suites" / "smoke.yaml"
    assert paths.find_suite("smoke") == smoke
    assert paths.find_suite("smoke.yaml") == smoke
    assert paths.find_suite("suites/smoke.yaml") == smoke
    mine = tmp_path / "mine.yaml"
    mine.write_text("version: 1\n")
    assert paths.find_suite(mine) == mine
    assert paths.find_suite("no_such_suite") == paths.Path("no_such_suite")


def test_scenes_cli_finds_a_suite_by_name(tmp_path, capsys):
    from consistnav_bt.cli import main

    assert main(["scenes", "show", "--suite", "smoke", "-o", str(tmp_path / "top.png")]) == 0
    assert (tmp_path / "top.png").stat().st_size > 0
