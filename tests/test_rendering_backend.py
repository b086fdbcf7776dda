"""MuJoCo's OpenGL backend, chosen by platform in one place (course_lib.rendering), and the one-line
error of the rendering functions where nothing can render."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from course_lib import rendering
from course_lib.rendering import GLBackend, RenderingUnavailableError, choose_gl_backend, configure_rendering

LIBRARIES = {"EGL": "libEGL.so.1", "OSMesa": "libOSMesa.so.8"}


@pytest.fixture
def machine(monkeypatch):
    """A machine to choose for: ``machine(system, libraries=(), **env)`` mocks ``platform.system()``,
    the libraries that ``ctypes`` finds and loads, and the display variables; returns the names of
    the libraries looked up."""
    looked_up = []

    def make(system, libraries=(), broken=(), **env):
        for var in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
            monkeypatch.delenv(var, raising=False)
        for var, value in env.items():
            monkeypatch.setenv(var, value)
        monkeypatch.setattr(rendering.platform, "system", lambda: system)

        def find_library(name):
            looked_up.append(name)
            return LIBRARIES[name] if name in libraries or name in broken else None

        def cdll(path, *args, **kwargs):
            if path in {LIBRARIES[name] for name in broken}:
                raise OSError(f"{path}: cannot open shared object file")
            return object()

        monkeypatch.setattr(rendering.ctypes.util, "find_library", find_library)
        monkeypatch.setattr(rendering.ctypes, "CDLL", cdll)
        return looked_up

    return make


def _one_line(text: str) -> bool:
    return "\n" not in text and len(text) < 400


def test_headless_linux_with_egl_picks_egl(machine):
    machine("Linux", libraries=("EGL", "OSMesa"))
    choice = choose_gl_backend()
    assert choice.name == "egl" and choice.available


def test_headless_linux_with_only_osmesa_picks_osmesa(machine):
    machine("Linux", libraries=("OSMesa",))
    choice = choose_gl_backend()
    assert choice.name == "osmesa" and choice.available


def test_a_libegl_that_does_not_load_falls_back_to_osmesa(machine):
    machine("Linux", libraries=("OSMesa",), broken=("EGL",))
    assert choose_gl_backend().name == "osmesa"


def test_headless_linux_with_neither_says_what_to_install(machine):
    machine("Linux")
    choice = choose_gl_backend()
    assert choice.name is None and not choice.available
    assert "apt install libegl1" in choice.problem and "libosmesa6" in choice.problem
    assert _one_line(choice.problem)


@pytest.mark.parametrize("display", ["DISPLAY", "WAYLAND_DISPLAY"])
def test_linux_with_a_display_keeps_the_default(machine, display):
    looked_up = machine("Linux", libraries=("EGL", "OSMesa"), **{display: ":0"})
    choice = choose_gl_backend()
    assert choice.name is None and choice.available
    assert looked_up == []  # no library lookup: MuJoCo's default (GLFW) draws on the display


@pytest.mark.parametrize("system", ["Darwin", "Windows"])
def test_macos_and_windows_keep_the_default(machine, system):
    looked_up = machine(system, libraries=("EGL", "OSMesa"))  # no display variable: still the default
    choice = choose_gl_backend()
    assert choice.name is None and choice.available and looked_up == []


@pytest.mark.parametrize("system", ["Linux", "Darwin", "Windows"])
def test_a_user_set_mujoco_gl_is_kept(machine, system, monkeypatch):
    machine(system, libraries=("EGL",), MUJOCO_GL="osmesa")
    monkeypatch.setattr(rendering, "_backend", None)
    monkeypatch.delitem(sys.modules, "mujoco")  # as before mujoco's first import
    choice = configure_rendering()
    assert choice.name is None and choice.available and "set by the user" in choice.reason
    assert os.environ["MUJOCO_GL"] == "osmesa"


def test_a_user_who_switched_rendering_off_is_told_so(machine):
    machine("Linux", libraries=("EGL",), MUJOCO_GL="disable")
    choice = choose_gl_backend()
    assert not choice.available and "MUJOCO_GL=disable" in choice.problem and _one_line(choice.problem)


def test_configure_sets_mujoco_gl_once(machine, monkeypatch):
    machine("Linux", libraries=("EGL",))
    monkeypatch.setattr(rendering, "_backend", None)
    monkeypatch.delitem(sys.modules, "mujoco")
    first = configure_rendering()
    assert first.name == "egl" and first.available and os.environ["MUJOCO_GL"] == "egl"
    assert configure_rendering() is first


def test_configure_after_mujoco_was_imported_says_to_restart(machine, monkeypatch):
    machine("Linux", libraries=("EGL",))
    monkeypatch.setattr(rendering, "_backend", None)
    assert "mujoco" in sys.modules
    choice = configure_rendering()
    assert not choice.available and "restart Python" in choice.problem and _one_line(choice.problem)


def test_import_course_lib_chooses_before_mujoco_is_imported():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    code = (
        "import json, os, course_lib\n"
        "from course_lib.rendering import configure_rendering\n"
        "c = configure_rendering()\n"
        "print(json.dumps([c.name, c.problem, os.environ.get('MUJOCO_GL')]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120, check=True)
    name, problem, variable = json.loads(out.stdout.strip().splitlines()[-1])
    assert problem is None or "restart Python" not in problem  # chosen before anything imported mujoco
    assert variable == name  # None where MuJoCo's default stays (a display, or nothing to render with)


# ------------------------------------------------------------------ where nothing can render
NOTHING = GLBackend(None, "Linux without a display: neither libEGL nor libOSMesa found", "MuJoCo cannot render here: install it.")


@pytest.fixture
def no_renderer(monkeypatch):
    monkeypatch.setattr(rendering, "_backend", NOTHING)
    return NOTHING.problem


def test_env_render_raises_one_clear_line(no_renderer):
    from course_lib.envs.kinova_ball_balance import KinovaBallBalanceEnv

    env = KinovaBallBalanceEnv(render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    with pytest.raises(RenderingUnavailableError) as info:
        env.render()
    assert str(info.value) == no_renderer
    env.step(np.zeros(2, dtype=np.float32))  # the physics goes on
    env.close()


def test_filmstrip_and_closeup_raise_one_clear_line(no_renderer):
    import gymnasium as gym

    from course_lib.lessons.ball_balance import plate_closeup
    from course_lib.viz.filmstrip import plot_filmstrip, render_states

    env = gym.make("course_lib/KinovaBallBalance-v0")
    env.reset(seed=0)
    model, qpos = env.unwrapped.model, env.unwrapped.data.qpos.copy()
    with pytest.raises(RenderingUnavailableError, match="cannot render"):
        render_states(model, qpos)
    with pytest.raises(RenderingUnavailableError, match="cannot render"):
        plot_filmstrip(model, {"qpos": [qpos, qpos], "t": [0.0, 0.01]}, frames=2)
    with pytest.raises(RenderingUnavailableError, match="cannot render"):
        plate_closeup(env)
    env.close()


def test_skip_without_rendering_prints_the_line_and_goes_on(no_renderer, capsys):
    from course_lib.envs.kinova_ball_balance import KinovaBallBalanceEnv

    ran = []
    with rendering.skip_without_rendering():
        env = KinovaBallBalanceEnv(render_mode="rgb_array", width=64, height=48)
        env.reset(seed=0)
        env.render()
        ran.append("after render")
    assert ran == []
    out = capsys.readouterr().out
    assert out.strip().endswith(no_renderer) and out.count("\n") == 1
    with pytest.raises(ValueError, match="not a rendering problem"), rendering.skip_without_rendering():
        raise ValueError("not a rendering problem")  # other errors are not hidden


def test_a_failing_opengl_context_becomes_one_clear_line(monkeypatch):
    import mujoco

    from course_lib.envs.quadruped import QuadrupedWalkEnv

    monkeypatch.setattr(rendering, "_backend", GLBackend("egl", "test"))
    monkeypatch.setattr(rendering.platform, "system", lambda: "Linux")

    def no_context(*args, **kwargs):
        raise RuntimeError("Cannot initialize a EGL device display.\nMore details here")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    env = QuadrupedWalkEnv(render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    with pytest.raises(RenderingUnavailableError) as info:
        env.render()
    message = str(info.value)
    assert _one_line(message) and "EGL device" in message and "libegl1" in message
    env.close()
