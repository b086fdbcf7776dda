"""meshcat itself, for :class:`~course_lib.viz.meshcat_viz.MeshcatScene`: importing it (or
:class:`ViewerUnavailable`, saying what to do), commands in the form its server and its msgpack
encoder take, calls to the server with a timeout, and the static HTML page of a scene built
without a server."""

from __future__ import annotations

import base64
import threading
import warnings
from pathlib import Path

import numpy as np

_INSTALL_HINT = "Install it with `pip install meshcat` (or `pip install course-lib[viz]`)."


class ViewerUnavailable(RuntimeError):
    """A 3-D viewer (its package or its server) is not available; the message says why and what to do."""


def _meshcat():
    """Import meshcat (quietly: its server module imports a deprecated pyzmq module) or explain why not."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.commands
            import meshcat.geometry
            import meshcat.path
    except ImportError as exc:
        raise ViewerUnavailable(f"The meshcat 3-D viewer is not available ({exc}). {_INSTALL_HINT}") from exc
    return meshcat


def _plain(value):
    """Replace numpy scalars/arrays by Python objects: meshcat's msgpack encoder rejects numpy types."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


class _Lowered:
    """An already-lowered meshcat command, for ``ViewerWindow.send``."""

    def __init__(self, data: dict):
        self.data = data

    def lower(self) -> dict:
        return self.data


def _call_with_timeout(fn, timeout: float, what: str):
    """Run ``fn()`` in a helper thread; raise :class:`ViewerUnavailable` if it takes longer than ``timeout``."""
    result: dict = {}

    def target():
        try:
            result["value"] = fn()
        except BaseException as exc:  # re-raised in the caller's thread
            result["error"] = exc

    thread = threading.Thread(target=target, daemon=True, name="meshcat-start")
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise ViewerUnavailable(f"{what} did not finish within {timeout:g} s.")
    if "error" in result:
        raise ViewerUnavailable(f"{what} failed: {result['error']}") from result["error"]
    return result["value"]


def _js_command(command: dict) -> str:
    """JavaScript handing one msgpack-encoded command to the viewer (as meshcat's server writes it)."""
    import umsgpack

    blob = base64.b64encode(umsgpack.packb(command)).decode()
    return (
        f'fetch("data:application/octet-binary;base64,{blob}").then(r => r.arrayBuffer())'
        ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n"
    )


def _offline_html(commands: list[dict]) -> str:
    """The page meshcat's server produces for ``get_scene``, built locally from lowered commands."""
    import meshcat

    script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    calls = "".join(_js_command(c) for c in commands)
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>MeshCat</title>\n"
        "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style></head>\n"
        '<body>\n<div id="meshcat-pane"></div>\n'
        f"<script>\n{script}\n</script>\n"
        f'<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n{calls}</script>\n'
        "</body>\n</html>\n"
    )
