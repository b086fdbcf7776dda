"""MuJoCo's OpenGL backend (``MUJOCO_GL``), chosen for this computer in one place.

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, to pick how it makes an OpenGL
context for offscreen rendering (``env.render()``, filmstrips, close-ups). ``import course_lib``
calls :func:`configure_rendering` before anything of the course imports mujoco:

* a ``MUJOCO_GL`` the user set is left as it is;
* on macOS and Windows, and on Linux with a display (``DISPLAY`` or ``WAYLAND_DISPLAY`` set),
  MuJoCo's own default is kept (a window-system context: GLFW);
* on Linux without a display, ``egl`` when ``libEGL`` can be loaded (GPU or Mesa drivers), else
  ``osmesa`` when ``libOSMesa`` can be loaded (software rendering), else nothing can render:
  the physics, the 3-D browser views (meshcat, rerun) and the plots still work, and every
  MuJoCo rendering function raises :class:`RenderingUnavailableError`, one line that says what
  to install (:func:`require_rendering`). A notebook cell that shows rendered pictures runs
  them inside :func:`skip_without_rendering`, which prints that line instead of stopping the
  notebook.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import dataclasses
import os
import platform
import sys

__all__ = [
    "GLBackend",
    "RenderingUnavailableError",
    "choose_gl_backend",
    "configure_rendering",
    "make_renderer",
    "require_rendering",
    "skip_without_rendering",
]

#: ``MUJOCO_GL`` values with which MuJoCo makes no OpenGL context at all.
DISABLED = ("disable", "disabled", "off", "false", "0")
#: What to install on a headless Linux machine (Debian and Ubuntu package names).
INSTALL_HINT = (
    "install EGL (`sudo apt install libegl1`; with an NVIDIA GPU its driver provides it) or, for software rendering, "
    "OSMesa (`sudo apt install libosmesa6`), then restart Python"
)


class RenderingUnavailableError(RuntimeError):
    """MuJoCo cannot render on this computer; the message is one line that says what to do."""


@dataclasses.dataclass(frozen=True)
class GLBackend:
    """The outcome of :func:`choose_gl_backend`.

    ``name``: the ``MUJOCO_GL`` value to set, or ``None`` to leave the variable as it is (the
    user's value, or MuJoCo's platform default). ``reason``: why, in a few words.
    ``problem``: ``None`` when MuJoCo should be able to render, else the one line
    :func:`require_rendering` raises.
    """

    name: str | None
    reason: str
    problem: str | None = None

    @property
    def available(self) -> bool:
        """Whether MuJoCo should be able to render with this choice."""
        return self.problem is None


def _library_loads(name: str) -> bool:
    """Whether the shared library ``name`` (``"EGL"`` for ``libEGL``) is found and loads."""
    path = ctypes.util.find_library(name)
    if not path:
        return False
    try:
        ctypes.CDLL(path)
    except OSError:
        return False
    return True


def choose_gl_backend(environ=None) -> GLBackend:
    """The ``MUJOCO_GL`` backend for this computer (see the module's docstring); changes nothing.

    ``environ``: the environment variables to read (``os.environ`` by default). The platform is
    ``platform.system()``; the libraries are looked up with ``ctypes.util.find_library`` and
    loaded with ``ctypes.CDLL``.
    """
    env = os.environ if environ is None else environ
    user = env.get("MUJOCO_GL")
    if user is not None and user.strip():
        if user.strip().lower() in DISABLED:
            return GLBackend(
                None,
                f"MUJOCO_GL={user} (set by the user)",
                f"MuJoCo rendering is switched off (MUJOCO_GL={user}); unset it to render.",
            )
        return GLBackend(None, f"MUJOCO_GL={user} (set by the user)")
    system = platform.system()
    if system in ("Darwin", "Windows"):
        return GLBackend(None, f"{system}: MuJoCo's default")
    if system != "Linux":
        return GLBackend(None, f"{system or 'unknown system'}: MuJoCo's default")
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return GLBackend(None, "Linux with a display: MuJoCo's default (GLFW)")
    if _library_loads("EGL"):
        return GLBackend("egl", "Linux without a display: libEGL found")
    if _library_loads("OSMesa"):
        return GLBackend("osmesa", "Linux without a display: libOSMesa found (software rendering)")
    return GLBackend(
        None,
        "Linux without a display: neither libEGL nor libOSMesa found",
        f"MuJoCo cannot render here (Linux without a display, no libEGL or libOSMesa): {INSTALL_HINT}.",
    )


_backend: GLBackend | None = None


def configure_rendering() -> GLBackend:
    """Choose MuJoCo's OpenGL backend for this computer and set ``MUJOCO_GL`` to it.

    Call it before mujoco is first imported (``import course_lib`` does); later calls change
    nothing more and return the same choice. Returns the :class:`GLBackend` chosen; when
    mujoco was imported before a backend could be set, its ``problem`` says to restart Python
    and import course_lib first.
    """
    global _backend
    if _backend is not None:
        return _backend
    choice = choose_gl_backend()
    if choice.name is not None:
        if "mujoco" in sys.modules:  # MuJoCo read MUJOCO_GL at its import, without this value
            choice = dataclasses.replace(
                choice,
                problem=f"mujoco was imported before course_lib could choose its renderer ({choice.name}): restart Python "
                "and import course_lib before mujoco, or set MUJOCO_GL before starting Python.",
            )
        os.environ["MUJOCO_GL"] = choice.name  # also for the processes started from here
    _backend = choice
    return choice


def require_rendering() -> None:
    """Raise :class:`RenderingUnavailableError` (one line: what to install or change) when
    MuJoCo cannot render on this computer; do nothing when it should be able to."""
    problem = configure_rendering().problem
    if problem is not None:
        raise RenderingUnavailableError(problem)


def make_renderer(model, height: int, width: int):
    """A ``mujoco.Renderer`` of ``model`` (``height`` x ``width`` pixels), or a
    :class:`RenderingUnavailableError` of one line when no OpenGL context can be made here."""
    import mujoco

    require_rendering()
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError:  # the image is larger than the model's offscreen buffer: MuJoCo says so
        raise
    except Exception as exc:
        backend = os.environ.get("MUJOCO_GL") or "MuJoCo's default"
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if platform.system() == "Linux":
            hint = (
                "install EGL (`sudo apt install libegl1`) or OSMesa (`sudo apt install libosmesa6`) and set MUJOCO_GL=egl "
                "or MUJOCO_GL=osmesa before starting Python"
            )
        else:
            hint = "update the graphics drivers, or unset MUJOCO_GL to use MuJoCo's default"
        raise RenderingUnavailableError(
            f"MuJoCo could not make an OpenGL context (MUJOCO_GL: {backend}; {detail}): {hint}."
        ) from None


@contextlib.contextmanager
def skip_without_rendering():
    """Run the ``with`` block; if MuJoCo cannot render here, print the one line that says what to
    install instead of raising, and skip the rest of the block."""
    try:
        yield
    except RenderingUnavailableError as exc:
        print(f"Rendered pictures skipped: {exc}")
