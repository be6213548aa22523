"""matplotlib imported by the command line without building its artists' property lists.

As matplotlib's modules are imported, every ``Artist`` subclass gets a ``set`` method whose
docstring lists the class's properties, each found by inspecting its setters and their
docstrings (``matplotlib.artist.kwdoc``), and the docstrings that interpolate
``%(Line2D:kwdoc)s`` and the like get the same lists. That was 0.2–0.3 s of the ~1.4 s of CPU
the command then spent importing pyvista's plotting layer (with matplotlib's pyplot) and VTK
(five fresh processes each way, load 4), for text that only ``help()`` shows; the frames now
import matplotlib's colour maps and the plots its figures, both without the lists. The command
line imports matplotlib without it (:func:`property_docs_skipped`); a library caller's
matplotlib is left alone.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

#: What the property lists read in a command-line process (``help(Line2D.set)``, say).
SKIPPED_DOC = "Properties: not listed here (gpm-fields' command line does not build this list)."


def _skipped(artist) -> str:
    return SKIPPED_DOC


@contextlib.contextmanager
def property_docs_skipped(skip: bool) -> Iterator[None]:
    """matplotlib's artists' property lists not built while the block imports matplotlib, when
    ``skip`` (the command line: :func:`gpm_fields.signals.installed`), also when some of them
    were imported before (the render effect's colour maps import ``matplotlib.artist``, then the
    plots import the figures); ``matplotlib.artist.kwdoc`` is itself again after the block."""
    if not skip:
        yield
        return
    import matplotlib.artist as artist

    real = getattr(artist, "kwdoc", None)
    if real is None:  # a matplotlib that builds its lists some other way: nothing to skip
        yield
        return
    artist.kwdoc = _skipped
    try:
        yield
    finally:
        artist.kwdoc = real
