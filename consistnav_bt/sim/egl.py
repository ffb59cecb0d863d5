"""The EGL renderer: pybullet's ``eglRenderer`` plugin on Mesa, and how to fail cleanly without it.

:class:`~consistnav_bt.sim.world.PyBulletWorld` renders with pybullet's TinyRenderer (a
software rasteriser, one thread) unless it is built with ``renderer="egl"``; then it loads
the ``eglRenderer`` plugin that ships in the pybullet wheel and renders with
``ER_BULLET_HARDWARE_OPENGL``: OpenGL through EGL, without a display. On a machine without
a GPU that OpenGL is Mesa's ``llvmpipe`` (a multi-threaded software rasteriser); Debian's
packages are ``libegl1`` and ``libgl1-mesa-dri`` (:data:`INSTALL_HINT`).

Three things this module takes care of, because the plugin does not:

Load order
    The plugin only draws the bodies created *after* it was loaded. Loaded after them it
    renders an empty scene and says nothing. :func:`load_plugin` therefore refuses a
    client that already has bodies (:class:`RendererError`), and the world loads it right
    after ``connect``; the world's self-check frame (a segmentation with no body in it is
    an error) catches whatever slips past.
A missing Mesa kills the process
    Without ``libEGL``, or with it but no usable driver, the plugin calls ``exit(1)`` from
    C: no exception, no message of ours. :func:`egl_problem` therefore renders one frame
    in a *child* process first (once per process, cached) and turns a failure into one
    line saying what to install; :func:`load_plugin` never loads the plugin before that
    probe has passed.
Threads
    llvmpipe starts one rendering thread per core. With several trial workers that
    oversubscribes the machine, so unless the user set ``LP_NUM_THREADS`` it is set to
    ``1`` (:data:`DEFAULT_THREADS`) in the process's environment before the plugin loads:
    one thread per worker, and ``workers x threads <= cores`` is the rule
    (:func:`thread_warning`). Mesa reads the variable once per process, when the first
    plugin loads.

The plugin also prints to the C ``stdout`` (its GL strings when it loads, ``ven = ...``
on *every* frame); :func:`quiet_native_output` sends file descriptors 1 and 2 to
``/dev/null`` around those calls, so a command's stdout stays its own (``--json``).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import ctypes.util
import functools
import importlib.util
import os
import subprocess
import sys
from dataclasses import dataclass

from consistnav_bt.errors import InputError

#: The renderers a world, a suite's ``camera.renderer`` and ``--renderer`` accept.
RENDERERS: tuple[str, ...] = ("tiny", "egl")
DEFAULT_RENDERER = "tiny"

#: Mesa's llvmpipe thread count variable, and the value used when the user did not set it.
THREADS_ENV = "LP_NUM_THREADS"
DEFAULT_THREADS = 1

#: What to install on Debian/Ubuntu when EGL is missing.
INSTALL_HINT = "apt-get install -y libegl1 libgl1-mesa-dri"

#: The probe's child process gives up after this long (a first LLVM compile is slow).
PROBE_TIMEOUT_S = 120.0


class RendererError(InputError):
    """The EGL renderer cannot run here, or was used wrongly (``error[no-egl]``): one line
    saying what is missing and how to install it."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 col: int | None = None, code: str = "no-egl"):
        super().__init__(message, file, line, col, code=code)


def plugin_path() -> str | None:
    """The ``eglRenderer`` extension module of the installed pybullet wheel, or None (what
    ``pkgutil.get_loader('eglRenderer').get_filename()`` names)."""
    try:
        spec = importlib.util.find_spec("eglRenderer")
    except (ImportError, ValueError):
        return None
    return spec.origin if spec is not None and spec.origin else None


def threads(environ: os._Environ | dict | None = None) -> int:
    """llvmpipe threads per process: ``LP_NUM_THREADS`` if set to a number, else
    :data:`DEFAULT_THREADS` (what :func:`set_thread_default` will set)."""
    env = os.environ if environ is None else environ
    try:
        return max(0, int(env.get(THREADS_ENV, DEFAULT_THREADS)))
    except (TypeError, ValueError):
        return DEFAULT_THREADS


def set_thread_default(environ: os._Environ | dict | None = None) -> None:
    """``LP_NUM_THREADS=1`` unless the user set it (call before the first plugin loads)."""
    env = os.environ if environ is None else environ
    env.setdefault(THREADS_ENV, str(DEFAULT_THREADS))


def thread_warning(workers: int, cores: int | None = None,
                   environ: os._Environ | dict | None = None) -> str | None:
    """A one-line warning when ``workers x threads`` exceeds the cores, else None."""
    cores = cores if cores is not None else (os.cpu_count() or 1)
    n = threads(environ)
    if workers * max(n, 1) <= cores:
        return None
    return (f"warning: --renderer egl with {workers} workers x {THREADS_ENV}={n} llvmpipe threads "
            f"is more than the {cores} cores; use fewer --workers or a smaller {THREADS_ENV}")


@contextlib.contextmanager
def quiet_native_output():
    """File descriptors 1 and 2 point at ``/dev/null`` inside the block (C ``printf`` of the
    plugin included: the C library's buffers are flushed before they are restored)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):
            pass
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _flush_c_streams()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved + [devnull]:
            os.close(fd)


@functools.lru_cache(maxsize=1)
def _libc():
    try:
        return ctypes.CDLL(None)
    except OSError:
        return None


def _flush_c_streams() -> None:
    """``fflush(NULL)``: what the plugin's ``printf`` buffered goes to ``/dev/null`` too."""
    libc = _libc()
    if libc is not None and hasattr(libc, "fflush"):
        libc.fflush(None)


@dataclass(frozen=True)
class Probe:
    """What :func:`probe` found: ``problem`` (one line, None when EGL works) and the
    OpenGL renderer string the plugin reported (``llvmpipe (LLVM 15.0.6, 256 bits)``)."""

    problem: str | None
    gl_renderer: str = ""


#: The child process of :func:`probe`: one red box in front of the camera; prints the
#: number of pixels that show a body, or exits non-zero the way the plugin does.
_PROBE_SCRIPT = r"""
import sys
import pybullet as pb
c = pb.connect(pb.DIRECT)
plugin = pb.loadPlugin(sys.argv[1], "_eglRendererPlugin", physicsClientId=c)
if plugin < 0:
    print("PROBE plugin-failed"); sys.exit(3)
v = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[0.5, 0.5, 0.5], rgbaColor=[1, 0, 0, 1], physicsClientId=c)
pb.createMultiBody(0, -1, v, [2, 0, 0.5], physicsClientId=c)
view = pb.computeViewMatrix((0, 0, 0.5), (1, 0, 0.5), (0, 0, 1))
proj = pb.computeProjectionMatrixFOV(60, 4 / 3, 0.1, 12)
seg = pb.getCameraImage(32, 24, view, proj, renderer=pb.ER_BULLET_HARDWARE_OPENGL, physicsClientId=c)[4]
print("PROBE pixels", sum(1 for s in list(getattr(seg, "flat", seg)) if s >= 0))
"""


def probe(environ: dict | None = None) -> Probe:
    """Render one frame with the plugin in a child process (see the module docstring).

    Checks, in order: the plugin is in the pybullet wheel, ``libEGL`` can be found, and a
    child process loads the plugin and renders a box that shows in the segmentation. The
    child gets ``environ`` (default: this process's environment with the thread default).
    """
    path = plugin_path()
    if path is None:
        return Probe("this pybullet has no eglRenderer plugin (pip install --force-reinstall "
                     "pybullet, a Linux wheel); or use --renderer tiny")
    if ctypes.util.find_library("EGL") is None:
        return Probe(f"libEGL is not installed; install Mesa ({INSTALL_HINT}) or use "
                     f"--renderer tiny")
    env = dict(os.environ if environ is None else environ)
    set_thread_default(env)
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_SCRIPT, path], env=env,
                              capture_output=True, text=True, timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return Probe(f"a test frame took over {PROBE_TIMEOUT_S:g} s in a child "
                     f"process; check Mesa ({INSTALL_HINT}) or use --renderer tiny")
    out = proc.stdout.splitlines()
    gl = next((ln.split("=", 1)[1].strip() for ln in out if ln.startswith("GL_RENDERER=")), "")
    pixels = next((ln.split()[-1] for ln in out if ln.startswith("PROBE pixels")), None)
    if proc.returncode != 0 or pixels is None:
        said = [ln.strip() for ln in (proc.stderr.splitlines() + out)
                if ln.strip() and "build time" not in ln and not ln.startswith("PROBE")]
        why = f" ({said[-1][:120]})" if said else ""
        return Probe(f"the eglRenderer plugin could not render a test frame{why}; "
                     f"install Mesa's EGL and llvmpipe ({INSTALL_HINT}) or use --renderer tiny", gl)
    if int(pixels) == 0:
        return Probe(f"the eglRenderer plugin rendered an empty test frame "
                     f"(GL renderer {gl or 'unknown'}); check Mesa ({INSTALL_HINT}) or use "
                     f"--renderer tiny", gl)
    return Probe(None, gl)


@functools.lru_cache(maxsize=1)
def cached_probe() -> Probe:
    """:func:`probe` once per process (the environment at the first call)."""
    return probe()


def egl_problem() -> str | None:
    """Why the EGL renderer cannot run here (one line, to follow ``renderer egl: ``), or
    None; cached per process."""
    return cached_probe().problem


def load_plugin(pb, client: int) -> int:
    """Load the plugin into pybullet ``client`` and return its id.

    Refuses (:class:`RendererError`) a client that already has bodies (they would not be
    drawn) and a machine where :func:`egl_problem` fails (the plugin would ``exit``);
    sets :data:`THREADS_ENV` unless the user did; silences the plugin's output.
    """
    bodies = pb.getNumBodies(physicsClientId=client)
    if bodies:
        raise RendererError(f"renderer egl: the eglRenderer plugin must be loaded before any body "
                            f"is created (client {client} already has {bodies}); it would render "
                            f"an empty scene. Load it right after pybullet.connect",
                            code="egl-load-order")
    problem = egl_problem()
    if problem is not None:
        raise RendererError(f"renderer egl: {problem}")
    set_thread_default()
    with quiet_native_output():
        plugin = pb.loadPlugin(plugin_path(), "_eglRendererPlugin", physicsClientId=client)
    if plugin < 0:
        raise RendererError(f"renderer egl: pybullet could not load the eglRenderer plugin; "
                            f"check Mesa ({INSTALL_HINT}) or use --renderer tiny")
    return plugin


#: pybullet clients of this process with the plugin loaded and no bodies, for the next EGL
#: world (:func:`acquire_client`); at most :data:`POOL_SIZE` are kept.
_POOL: list[int] = []
POOL_SIZE = 2


def acquire_client(pb) -> int:
    """A DIRECT pybullet client with the plugin loaded and no bodies: a pooled one, or a
    new one (:func:`load_plugin` right after ``connect``).

    Loading the plugin costs about 0.4 s (an OpenGL context, its shaders compiled by LLVM),
    more than a trial episode's other setup together; a client handed back with
    :func:`release_client` is emptied with ``resetSimulation``, which keeps the plugin
    drawing the bodies created afterwards, so a worker pays the load once.
    """
    while _POOL:
        client = _POOL.pop()
        if pb.isConnected(physicsClientId=client) and not pb.getNumBodies(physicsClientId=client):
            return client
    client = pb.connect(pb.DIRECT)
    try:
        load_plugin(pb, client)
    except BaseException:
        pb.disconnect(physicsClientId=client)
        raise
    return client


def release_client(pb, client: int, keep: bool = True) -> None:
    """Empty ``client`` (``resetSimulation``) and keep it for the next :func:`acquire_client`,
    or disconnect it when :data:`POOL_SIZE` are kept already or ``keep`` is False (a client
    that failed its self-check); quietly: the plugin says goodbye on stdout."""
    with quiet_native_output():
        try:
            if keep and len(_POOL) < POOL_SIZE and client not in _POOL:
                pb.resetSimulation(physicsClientId=client)
                _POOL.append(client)
                _drain_at_exit(pb)
            else:
                pb.disconnect(physicsClientId=client)
        except pb.error:
            pass


@functools.lru_cache(maxsize=1)
def _drain_at_exit(pb) -> None:
    """Once per process: disconnect the kept clients at exit, quietly (pybullet's own
    clean-up would let the plugin print its goodbye after a command's output)."""
    atexit.register(drain_pool, pb)


def drain_pool(pb) -> None:
    """Disconnect every kept client (the next EGL world loads the plugin afresh)."""
    while _POOL:
        release_client(pb, _POOL.pop(), keep=False)


def tiny_pixel_grid(proj, width: int, height: int) -> list[float]:
    """An OpenGL projection matrix moved by half a pixel left and down, so OpenGL samples
    the pixels where TinyRenderer does.

    OpenGL samples each pixel at its centre; pybullet's TinyRenderer at its corner, half a
    pixel off in x and in y. Uncorrected, a slanted floor's depth differs by millimetres
    (4 mm median at 320x240) and 0.5% of the segmentation pixels at the silhouettes; with
    this shift both renderers see the same rays (segmentation agreeing on about 99.9% of
    pixels, depth to about 1e-4 m: ``tests/test_renderer.py``). ``proj`` is pybullet's
    column-major 4x4; entries 8 and 9 are the off-centre terms, one pixel being ``2/width``
    (``2/height``) in normalised device coordinates.
    """
    out = [float(v) for v in proj]
    out[8] -= 1.0 / width
    out[9] -= 1.0 / height
    return out


def check_renderer(name: str) -> str:
    """``name`` if it is a known renderer, else :class:`RendererError` (``bad-renderer``)."""
    if name not in RENDERERS:
        raise RendererError(f"unknown renderer {name!r}; expected one of {', '.join(RENDERERS)}",
                            code="bad-renderer")
    return name
