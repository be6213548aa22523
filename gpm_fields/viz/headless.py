"""Headless OpenGL for VTK: which off-screen window class to use when there is no display.

With no X display (no ``DISPLAY``/``WAYLAND_DISPLAY``) VTK's PyPI wheel can render
through EGL (Mesa's ``libEGL_mesa`` + llvmpipe: Debian packages ``libegl1``,
``libegl-mesa0``, ``libgl1-mesa-dri``) or OSMesa (``libOSMesa.so.8``: Debian
``libosmesa6``). :func:`select_headless_backend` picks the first one whose libraries
load, by setting ``VTK_DEFAULT_OPENGL_WINDOW`` before the first render window is made
(unless it is already set), so VTK does not first try X and print a warning.
"""

from __future__ import annotations

import ctypes
import os
import sys


def _loads(*names: str) -> bool:
    for name in names:
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def egl_available() -> bool:
    """True when an EGL with a vendor library (Mesa or a GPU driver) can be loaded."""
    return _loads("libEGL.so.1") and _loads("libEGL_mesa.so.0", "libEGL_nvidia.so.0")


def osmesa_available() -> bool:
    return _loads("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")


#: Parts of the file names of OpenGL drivers (Mesa's DRI/gallium and OSMesa, NVIDIA's).
_DRIVER_NAMES = ("_dri.so", "libgallium", "libOSMesa", "libnvidia-glcore", "libnvidia-eglcore", "libGLX_nvidia")


def opengl_started() -> bool:
    """True when this process has loaded an OpenGL driver, i.e. has rendered (Linux: read off
    ``/proc/self/maps``; True when that cannot be read). A driver is loaded with the first
    context, not by importing VTK; a process forked after that inherits the driver's state
    without its threads (llvmpipe's rasterisers), so frame workers are then spawned instead."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            return any(name in line for line in maps for name in _DRIVER_NAMES)
    except OSError:
        return True


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def select_headless_backend() -> str | None:
    """Choose VTK's OpenGL window class when there is no display; returns its name or None.

    Sets ``VTK_DEFAULT_OPENGL_WINDOW`` (only if unset, only on Linux without a
    display) to ``vtkEGLRenderWindow`` when EGL loads, else ``vtkOSOpenGLRenderWindow``
    when OSMesa loads. Raises RuntimeError naming the Debian packages when neither does.
    """
    if not sys.platform.startswith("linux") or has_display():
        return None
    chosen = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    if chosen:
        return chosen
    if egl_available():
        chosen = "vtkEGLRenderWindow"
    elif osmesa_available():
        chosen = "vtkOSOpenGLRenderWindow"
    else:
        raise RuntimeError(
            "render: no display and no off-screen OpenGL: install EGL (Debian: libegl1 libegl-mesa0 "
            "libgl1-mesa-dri) or OSMesa (Debian: libosmesa6), or run under Xvfb"
        )
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = chosen
    return chosen
