"""The renderer choice (issue 10): ``tiny | egl`` in a suite's ``camera:``, ``--renderer`` on
the commands, the run hash, EGL frames against TinyRenderer's, the plugin's load order and
its failures, each one line.

Tests that need a working EGL (pybullet's eglRenderer plugin on Mesa) are skipped where
it cannot run, and the run ends with one loud line saying so (``conftest.py``); ``.ci/run``
installs Mesa so CI runs them. No test reads the clock.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from consistnav_bt.cli import main
from consistnav_bt.errors import InputError
from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim import egl
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld, pb
from consistnav_bt.task import FORWARD, LEFT
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.suite import DEFAULT_CAMERA, SuiteError, suite_from_text
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler

ROOT = Path(__file__).resolve().parents[1]
SUITE = """version: 1
name: cam
scenes:
  generator: apartment
  seeds: [1, 2]
episodes_per_scene: 1
protocol: {max_steps: 30}
"""
#: The skip reason every EGL test gives (conftest.py counts them for its loud line).
EGL_SKIP = "EGL renderer unavailable"


@pytest.fixture
def need_egl():
    problem = egl.egl_problem()
    if problem is not None:
        pytest.skip(f"{EGL_SKIP}: {problem}")


@pytest.fixture
def fresh_probe():
    """The probe's per-process cache emptied before and after (a test changes what it sees),
    and no kept EGL client (the next EGL world loads the plugin, so it meets the probe)."""
    egl.drain_pool(pb)
    egl.cached_probe.cache_clear()
    yield
    egl.cached_probe.cache_clear()


def errors_of(text: str) -> list[str]:
    with pytest.raises(SuiteError) as info:
        suite_from_text(text, "cam.yaml")
    return str(info.value).splitlines()


# -- the suite's camera: and the option ---------------------------------------------------
def test_a_suite_without_camera_renders_with_tinyrenderer_at_320x240():
    suite = suite_from_text(SUITE, "cam.yaml")
    assert suite.camera == {}
    assert suite.camera_settings() == DEFAULT_CAMERA == {"renderer": "tiny", "width": 320, "height": 240}
    assert suite.camera_settings("egl") == {"renderer": "egl", "width": 320, "height": 240}


def test_the_suite_camera_is_read_and_the_option_wins_over_it():
    suite = suite_from_text(SUITE + "camera: {renderer: egl, width: 640, height: 480}\n", "cam.yaml")
    assert suite.camera_settings() == {"renderer": "egl", "width": 640, "height": 480}
    assert suite.camera_settings("tiny") == {"renderer": "tiny", "width": 640, "height": 480}
    assert suite.where("camera", "renderer") == (8, 20)


def test_camera_errors_are_one_positioned_line_each():
    lines = errors_of(SUITE + "camera:\n  renderr: egl\n  width: 8\n  height: big\n")
    assert lines == [
        "cam.yaml:9:3: error[bad-suite]: unknown key 'renderr' in camera; did you mean 'renderer'? "
        "(expected renderer, width, height)",
        "cam.yaml:10:10: error[bad-suite]: camera.width must be an integer number of pixels in "
        "[16, 2048], not 8",
        "cam.yaml:11:11: error[bad-suite]: camera.height must be an integer number of pixels in "
        "[16, 2048], not 'big'",
    ]
    assert errors_of(SUITE + "camera: {renderer: egll}\n") == [
        "cam.yaml:8:20: error[bad-suite]: camera.renderer must be one of tiny, egl, not 'egll'; "
        "did you mean 'egl'?"]
    (line,) = errors_of(SUITE + "camera: egl\n")
    assert line.startswith("cam.yaml:8:9: error[bad-suite]: camera must be a mapping")


@pytest.mark.parametrize("argv", [
    ["trial", "--tree", "consistnav.yaml", "--suite", "smoke", "--out", "x", "--renderer", "vulkan"],
    ["ablate", "--suite", "smoke", "--out", "x", "--renderer", "vulkan"],
    ["scenes", "render", "studio", "-o", "x.png", "--renderer", "vulkan"],
])
def test_an_unknown_renderer_on_the_command_line_is_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err.splitlines()[-1].endswith("argument --renderer: invalid choice: 'vulkan' "
                                         "(choose from 'tiny', 'egl')")


def test_an_unknown_renderer_in_the_python_api_is_refused(tmp_path):
    tree = tmp_path / "tree.yaml"
    tree.write_text("version: 1\nname: t\nroot: Running\n")
    with pytest.raises(InputError, match=r"--renderer must be one of tiny, egl, not 'vulkan'"):
        run_trial(tree, "smoke", tmp_path / "out", renderer="vulkan", progress=False)
    with pytest.raises(egl.RendererError, match="unknown renderer 'vulkan'"):
        PyBulletWorld(generate(1), renderer="vulkan")


# -- the run hash -------------------------------------------------------------------------
def synthetic(tmp_path, out, **kw):
    tree = tmp_path / "tree.yaml"
    tree.write_text("version: 1\nname: t\nroot: Running\n")
    suite = tmp_path / "cam.yaml"
    suite.write_text(SUITE)
    return run_trial(tree, suite, tmp_path / out, episode_fn=synthetic_episode,
                     sampler=synthetic_sampler, progress=False, **kw)


def test_the_renderer_is_in_run_json_and_the_run_hash_and_a_resume_with_another_is_refused(tmp_path):
    synthetic(tmp_path, "tiny", episodes=1)
    synthetic(tmp_path, "egl", episodes=1, renderer="egl")
    tiny = json.loads((tmp_path / "tiny" / "run.json").read_text())
    other = json.loads((tmp_path / "egl" / "run.json").read_text())
    assert tiny["config"]["camera"] == {"renderer": "tiny", "width": 320, "height": 240}
    assert other["config"]["camera"] == {"renderer": "egl", "width": 320, "height": 240}
    assert tiny["run_hash"] != other["run_hash"]
    with pytest.raises(InputError) as info:
        synthetic(tmp_path, "tiny", episodes=2, resume=True, renderer="egl")
    assert "config.camera changed since the run started" in str(info.value)
    assert '"renderer":"tiny"' in str(info.value) and len(str(info.value).splitlines()) == 1
    assert synthetic(tmp_path, "tiny", episodes=2, resume=True, renderer="tiny").ran == 1


# -- the preflight and the probe's failures ------------------------------------------------
NO_EGL = "libEGL is not installed; install Mesa (apt-get install -y libegl1 libgl1-mesa-dri) or use --renderer tiny"


def test_trial_with_renderer_egl_where_egl_is_missing_fails_in_one_line_before_any_folder(
        tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(egl, "egl_problem", lambda: NO_EGL)
    out = tmp_path / "run"
    code = main(["trial", "--tree", "consistnav.yaml", "--suite", "smoke", "--out", str(out),
                 "--renderer", "egl", "--no-progress"])
    assert code == 1 and not out.exists()
    assert capsys.readouterr().err.splitlines() == [f"error[no-egl]: --renderer egl: {NO_EGL}"]
    suite = tmp_path / "cam.yaml"
    suite.write_text(SUITE + "camera: {renderer: egl}\n")
    code = main(["trial", "--tree", "consistnav.yaml", "--suite", str(suite), "--out", str(out),
                 "--no-progress"])
    assert code == 1 and not out.exists()
    assert capsys.readouterr().err.splitlines() == [f"{suite}:8:20: error[no-egl]: camera.renderer: "
                                                    f"egl: {NO_EGL}"]


def test_a_missing_plugin_gives_one_line_from_the_world_and_the_command(fresh_probe, tmp_path,
                                                                       capsys, monkeypatch):
    monkeypatch.setattr(egl, "plugin_path", lambda: None)
    with pytest.raises(egl.RendererError) as info:
        PyBulletWorld(generate(1), CameraSpec(width=32, height=24), renderer="egl")
    message = str(info.value)
    assert message == ("error[no-egl]: renderer egl: this pybullet has no eglRenderer plugin (pip "
                       "install --force-reinstall pybullet, a Linux wheel); or use --renderer tiny")
    code = main(["scenes", "render", "studio", "--renderer", "egl", "-o", str(tmp_path / "f.png")])
    assert code == 1 and capsys.readouterr().err.splitlines() == [message]
    assert not (tmp_path / "f.png").exists()


def test_a_missing_mesa_driver_is_caught_by_the_probe_in_a_child_process(tmp_path):
    if egl.plugin_path() is None:
        pytest.skip(f"{EGL_SKIP}: no eglRenderer plugin to probe with")
    env = {**os.environ, "LIBGL_DRIVERS_PATH": str(tmp_path), "__EGL_VENDOR_LIBRARY_DIRS": str(tmp_path)}
    problem = egl.probe(env).problem
    assert problem is not None and "\n" not in problem
    assert problem.startswith(("the eglRenderer plugin could not render a test frame",
                               "libEGL is not installed"))
    assert problem.endswith("(apt-get install -y libegl1 libgl1-mesa-dri) or use --renderer tiny")


def test_the_thread_rule():
    env: dict = {}
    egl.set_thread_default(env)
    assert env == {"LP_NUM_THREADS": "1"} and egl.threads(env) == 1
    user = {"LP_NUM_THREADS": "3"}
    egl.set_thread_default(user)
    assert user == {"LP_NUM_THREADS": "3"} and egl.threads(user) == 3
    assert egl.thread_warning(2, cores=2, environ={}) is None
    assert egl.thread_warning(2, cores=2, environ=user) == (
        "warning: --renderer egl with 2 workers x LP_NUM_THREADS=3 llvmpipe threads is more than "
        "the 2 cores; use fewer --workers or a smaller LP_NUM_THREADS")


def test_the_preflight_warns_in_one_line_when_workers_x_threads_exceed_the_cores(monkeypatch):
    from consistnav_bt.trials.episode import preflight

    suite = suite_from_text(SUITE, "cam.yaml")
    monkeypatch.setattr(egl, "egl_problem", lambda: None)
    monkeypatch.setenv("LP_NUM_THREADS", "3")
    cores = os.cpu_count() or 1
    assert preflight(suite, {"camera": suite.camera_settings()}, cores) == []  # tiny: nothing
    (line,) = preflight(suite, {"camera": suite.camera_settings("egl")}, cores)
    assert line == (f"warning: --renderer egl with {cores} workers x LP_NUM_THREADS=3 llvmpipe "
                    f"threads is more than the {cores} cores; use fewer --workers or a smaller "
                    f"LP_NUM_THREADS")


# -- the load order -----------------------------------------------------------------------
def test_the_plugin_is_refused_once_a_body_exists():
    client = pb.connect(pb.DIRECT)
    try:
        shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[0.5] * 3, physicsClientId=client)
        pb.createMultiBody(0, -1, shape, [2, 0, 0.5], physicsClientId=client)
        with pytest.raises(egl.RendererError) as info:
            egl.load_plugin(pb, client)
        assert info.value.code == "egl-load-order"
        assert "must be loaded before any body is created" in str(info.value)
        assert len(str(info.value).splitlines()) == 1
    finally:
        pb.disconnect(physicsClientId=client)


def test_a_plugin_loaded_after_the_bodies_draws_nothing_and_the_self_check_says_so(need_egl):
    world = PyBulletWorld(generate(1), CameraSpec(width=32, height=24))  # bodies first ...
    client = world.client
    with egl.quiet_native_output():  # ... then the plugin, bypassing the guard
        world._plugin = pb.loadPlugin(egl.plugin_path(), "_eglRendererPlugin", physicsClientId=world.client)
    world.renderer, world._unchecked = "egl", True
    with pytest.raises(egl.RendererError) as info:
        world.reset()
    assert info.value.code == "egl-empty-frame" and "self-check frame of scene 'apartment-1' is empty" \
        in str(info.value)
    assert world.client is None  # the self-check closed the world ...
    assert client not in egl._POOL  # ... and did not keep its client


# -- EGL frames ---------------------------------------------------------------------------
def frames(seed: int, renderer: str, camera: CameraSpec, actions) -> list:
    with PyBulletWorld(generate(seed), camera, renderer=renderer) as world:
        world.reset()
        return [world.step(a) for a in actions]


@pytest.mark.parametrize("seed", [1, 2])
def test_egl_frames_agree_with_tinyrenderer_on_segmentation_and_depth(need_egl, seed):
    camera = CameraSpec()
    actions = [FORWARD if k % 3 == 0 else LEFT for k in range(12)]
    for a, b in zip(frames(seed, "tiny", camera, actions), frames(seed, "egl", camera, actions)):
        assert (a.seg == b.seg).mean() >= 0.99
        assert (np.isnan(a.depth) == np.isnan(b.depth)).mean() >= 0.99
        both = np.isfinite(a.depth) & np.isfinite(b.depth)
        diff = np.abs(a.depth - b.depth)[both]
        # depth agrees to 1e-3: 1 mm at the median, 1 mm per metre of range on 99% of pixels
        # (what is left is ~1e-4 relative: the two pipelines' float precision, not geometry)
        assert np.median(diff) <= 1e-3 and (diff <= 1e-3 * a.depth[both]).mean() >= 0.99
        assert a.rgb.shape == b.rgb.shape and b.rgb.any()


def test_a_kept_egl_client_renders_as_a_fresh_one(need_egl):
    """Closing an EGL world keeps its client (emptied) for the next one; the next world's
    frames are those of a world on a client of its own, to the bit."""
    camera = CameraSpec(width=64, height=48)
    egl.drain_pool(pb)
    fresh = frames(2, "egl", camera, [LEFT, FORWARD])
    assert len(egl._POOL) == 1
    kept = egl._POOL[0]
    frames(1, "egl", camera, [LEFT])  # another scene on the kept client
    with PyBulletWorld(generate(2), camera, renderer="egl") as world:
        assert world.client == kept
        world.reset()
        again = [world.step(LEFT), world.step(FORWARD)]
    for a, b in zip(fresh, again):
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.seg, b.seg)
        assert np.array_equal(a.depth, b.depth, equal_nan=True)


def test_egl_says_nothing_on_stdout_and_sets_one_llvmpipe_thread(need_egl, capfd, monkeypatch):
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    egl.drain_pool(pb)  # so this world loads the plugin
    with PyBulletWorld(generate(1), CameraSpec(width=32, height=24), renderer="egl") as world:
        world.reset()
        world.step(LEFT)
        assert world.render_count == 2  # the first frame is the self-check, no extra render
    assert os.environ["LP_NUM_THREADS"] == "1"
    out, err = capfd.readouterr()
    assert out == "" and "EGL" not in err


def test_a_trial_with_renderer_egl_runs_the_real_stack(need_egl, tmp_path):
    suite = tmp_path / "cam.yaml"
    suite.write_text(SUITE.replace("max_steps: 30", "max_steps: 6") + "camera: {width: 64, height: 48}\n")
    result = run_trial(ROOT / "trees" / "consistnav.yaml", suite, tmp_path / "run", episodes=1,
                       renderer="egl", progress=False)
    (record,) = result.records
    assert record["error"] is None and record["steps"] == 6
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["config"]["camera"] == {"renderer": "egl", "width": 64, "height": 48}
