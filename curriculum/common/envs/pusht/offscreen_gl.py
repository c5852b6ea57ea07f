"""Offscreen OpenGL for ``PushTEnv.render()``, chosen only when something renders.

``import mujoco`` loads the GL backend that ``MUJOCO_GL`` names, and its osmesa backend
needs libOSMesa even in a run that never draws a frame. So ``pusht_env`` sets
``MUJOCO_GL=disable`` unless the user chose a backend, which keeps importing the env,
stepping it and training free of any GL library. The first ``render()`` then calls
``ensure_gl_context()``: a backend the user chose (``MUJOCO_GL=egl`` on a GPU machine,
say) is used as mujoco loaded it; otherwise OSMesa, software GL that runs anywhere
libosmesa6 is installed. Without it, rendering fails with one line naming the package,
and so it does when the user set ``MUJOCO_GL=osmesa`` on a machine without libOSMesa
(where ``import mujoco`` itself would die in PyOpenGL): mujoco is then imported without
GL.
"""

import ctypes
import ctypes.util
import os

INSTALL_HINT = (
    "install the libosmesa6 package (apt-get install libosmesa6), "
    "or set MUJOCO_GL=egl on a machine with a GPU"
)


class NoGLError(RuntimeError):
    """No OpenGL backend can be loaded, so nothing can be rendered."""


def _osmesa_loads() -> bool:
    library = ctypes.util.find_library("OSMesa")
    try:
        return library is not None and ctypes.CDLL(library) is not None
    except OSError:
        return False


def mujoco_gl_for_import(chosen: str) -> str:
    """The MUJOCO_GL value to import mujoco with: ``chosen``, unless it is osmesa and
    libOSMesa cannot load (then "disable", and the first render says what to install).
    """
    return "disable" if chosen.lower() == "osmesa" and not _osmesa_loads() else chosen


def ensure_gl_context() -> None:
    """Make ``mujoco.Renderer`` able to open an offscreen context, or raise
    NoGLError."""
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "GLContext", None) is not None:
        return  # mujoco already loaded the backend MUJOCO_GL names
    library = ctypes.util.find_library("OSMesa")
    try:
        if library is None:
            raise OSError("libOSMesa not found")
        # PyOpenGL would fail later, with a traceback, on a broken lib
        ctypes.CDLL(library)
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
        from mujoco.osmesa import GLContext
    except (OSError, ImportError, AttributeError) as error:
        raise NoGLError(
            f"cannot render: no OpenGL library loads ({error}); {INSTALL_HINT}"
        ) from None
    # mujoco.Renderer reads its context class from this module when it is created.
    gl_context.GLContext = GLContext
