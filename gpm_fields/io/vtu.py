"""A VTK XML UnstructuredGrid (.vtu) writer built for time series.

Every file of a series holds the same geometry and the same static arrays;
only a few point arrays change from step to step. :class:`VtuSeriesWriter`
therefore encodes (and compresses) the geometry and the static arrays once,
keeps their bytes, and for each step encodes only the arrays of that step,
then writes the cached bytes and the new ones into one file.

File layout (VTK XML file formats, version 1.0):

- ``header_type="UInt64"``, ``byte_order="LittleEndian"``, and
  ``compressor="vtkZLibDataCompressor"`` or ``"vtkLZ4DataCompressor"`` unless
  the compression is "none";
- every DataArray is ``format="appended"`` into one
  ``<AppendedData encoding="raw">`` section: geometry first, then the static
  arrays, then the step's arrays, so the offsets of the cached part never
  change;
- an appended array is, uncompressed, its byte count (UInt64) then its bytes;
  compressed, the header ``[n_blocks, block_size, last_partial_size,
  compressed_size_0, …]`` (UInt64; ``last_partial_size`` is 0 when the last
  block is full) then the compressed blocks, each block holding
  ``block_size`` bytes of the array before compression;
- FieldData holds ``TimeValue`` (Float64, the step's time in µs),
  ``units`` (String, one "name=unit" entry per array plus "length" and
  "time"), ``static_arrays`` (String, the names of the arrays that do not
  change with time) and the caller's attributes (String or Float64), all
  inline ascii; each point DataArray also carries a ``units`` XML attribute,
  which VTK ignores.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .common import SeriesSpec, format_float, xml_attribute

#: Bytes of array data per compressed block: VTK's own writer default, which
#: every VTK and ParaView version reads.
BLOCK_SIZE = 32768

# The cached part is encoded once but written into every step, so its size
# counts once per step; on tetra connectivity, level 4 is within 0.5 % of
# level 6's size at a quarter of its time (levels above 6 only get slower).
# A step's arrays are encoded every step and are mostly float noise that
# barely compresses, so they get the fastest level.
CACHED_ZLIB_LEVEL = 4
STEP_ZLIB_LEVEL = 1

#: VTK's type names by numpy (kind, itemsize).
VTK_TYPE_NAMES = {
    ("f", 4): "Float32",
    ("f", 8): "Float64",
    ("i", 1): "Int8",
    ("u", 1): "UInt8",
    ("i", 2): "Int16",
    ("u", 2): "UInt16",
    ("i", 4): "Int32",
    ("u", 4): "UInt32",
    ("i", 8): "Int64",
    ("u", 8): "UInt64",
}

COMPRESSOR_NAMES = {"zlib": "vtkZLibDataCompressor", "lz4": "vtkLZ4DataCompressor"}

_FOOTER = b"\n  </AppendedData>\n</VTKFile>\n"


def vtk_type_name(array: np.ndarray) -> str:
    return VTK_TYPE_NAMES[(array.dtype.kind, array.dtype.itemsize)]


def block_compressor(compression: str, level: int) -> Callable[[memoryview], bytes]:
    """A function that compresses one block the way VTK's compressor of that
    name decompresses it."""
    if compression == "zlib":
        return lambda block: zlib.compress(block, level)
    if compression == "lz4":
        # Python's standard library has no LZ4; VTK's own compressor is the
        # reference implementation of this format anyway.
        from vtkmodules.vtkIOCore import vtkLZ4DataCompressor

        compressor = vtkLZ4DataCompressor()

        def compress_lz4(block: memoryview) -> bytes:
            return bytes(memoryview(compressor.Compress(block, len(block))))

        return compress_lz4
    raise ValueError(f"no block compressor for {compression!r}")


def encode_appended(array: np.ndarray, compression: str, level: int) -> bytes:
    """One array's bytes as they go into ``<AppendedData encoding="raw">``,
    with the UInt64 header of VTK's XML formats."""
    raw = np.ascontiguousarray(array).reshape(-1).view(np.uint8).data
    if compression == "none":
        return struct.pack("<Q", len(raw)) + raw.tobytes()
    compress = block_compressor(compression, level)
    blocks = [compress(raw[start : start + BLOCK_SIZE]) for start in range(0, len(raw), BLOCK_SIZE)]
    header = np.array([len(blocks), BLOCK_SIZE, len(raw) % BLOCK_SIZE, *map(len, blocks)], dtype="<u8")
    return header.tobytes() + b"".join(blocks)


@dataclass(frozen=True)
class _Encoded:
    """An array encoded for the appended section, and the XML element that
    points to it (with ``{offset}`` left to fill in)."""

    element: str
    payload: bytes


def _data_array(array: np.ndarray, name: str, compression: str, level: int, extra: str = "") -> _Encoded:
    components = 1 if array.ndim == 1 else array.shape[1]
    element = (
        f'<DataArray type="{vtk_type_name(array)}" Name={xml_attribute(name)} '
        f'NumberOfComponents="{components}" format="appended" offset="{{offset}}"{extra}/>'
    )
    return _Encoded(element, encode_appended(array, compression, level))


def _string_array(name: str, values: list[str]) -> str:
    """An inline ascii String array: VTK writes each string as its bytes (as
    signed chars) followed by a 0."""
    codes = []
    for value in values:
        codes.extend(np.frombuffer(value.encode("utf-8"), dtype=np.int8).tolist())
        codes.append(0)
    text = " ".join(map(str, codes))
    attribute = xml_attribute(name)
    return f'<Array type="String" Name={attribute} NumberOfTuples="{len(values)}" format="ascii">{text}</Array>'


def _float64_array(name: str, value: float) -> str:
    return (
        f'<DataArray type="Float64" Name={xml_attribute(name)} NumberOfTuples="1" '
        f'format="ascii">{format_float(value)}</DataArray>'
    )


def _place(encoded: list[_Encoded], start: int) -> tuple[list[str], int]:
    """The XML elements of consecutive appended arrays starting at byte
    ``start`` of the appended section, and the byte after the last one."""
    elements = []
    offset = start
    for item in encoded:
        elements.append(item.element.replace("{offset}", str(offset)))
        offset += len(item.payload)
    return elements, offset


class VtuSeriesWriter:
    """Writes the VTU files of one series, encoding what they share only once.

    Parameters
    ----------
    spec : the checked inputs of the export (geometry, static arrays, units,
        compression, attributes).
    """

    def __init__(self, spec: SeriesSpec):
        self.spec = spec
        compression = spec.compression
        geometry = spec.geometry
        n_cells = geometry.n_cells
        offsets = np.arange(1, n_cells + 1, dtype="<i8") * geometry.kind.nodes
        types = np.full(n_cells, geometry.kind.vtk_id, dtype=np.uint8)
        level = CACHED_ZLIB_LEVEL
        points = _data_array(geometry.points, "Points", compression, level)
        cells = [
            _data_array(geometry.connectivity.reshape(-1), "connectivity", compression, level),
            _data_array(offsets, "offsets", compression, level),
            _data_array(types, "types", compression, level),
        ]
        static = [
            _data_array(values, name, compression, level, self._units_attribute(name))
            for name, values in spec.static.items()
        ]
        (points_element,), end = _place([points], 0)
        cell_elements, end = _place(cells, end)
        self._static_elements, end = _place(static, end)
        self._cached_payload = b"".join(item.payload for item in (points, *cells, *static))
        assert end == len(self._cached_payload)
        self._field_data = self._constant_field_data()
        self._geometry_xml = (
            "      <Points>\n        " + points_element + "\n      </Points>\n"
            "      <Cells>\n        " + "\n        ".join(cell_elements) + "\n      </Cells>\n"
        )
        self._header_start = (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            f'header_type="UInt64"{self._compressor_attribute()}>\n'
            "  <UnstructuredGrid>\n"
        )

    def write_step(self, path: Path, time: float, arrays: Mapping[str, np.ndarray]) -> None:
        """Write one step's VTU: the cached geometry and static arrays plus
        ``arrays`` (already converted for output), with ``time`` (µs) as its
        TimeValue."""
        step = [
            _data_array(values, name, self.spec.compression, STEP_ZLIB_LEVEL, self._units_attribute(name))
            for name, values in arrays.items()
        ]
        step_elements, _ = _place(step, len(self._cached_payload))
        header = self._header(time, self._static_elements + step_elements)
        with open(path, "wb") as stream:
            stream.write(header)
            stream.write(self._cached_payload)
            for item in step:
                stream.write(item.payload)
            stream.write(_FOOTER)

    def _header(self, time: float, point_elements: list[str]) -> bytes:
        geometry = self.spec.geometry
        point_data = "".join(f"        {element}\n" for element in point_elements)
        text = (
            self._header_start
            + "    <FieldData>\n      "
            + _float64_array("TimeValue", time)
            + "\n"
            + self._field_data
            + "    </FieldData>\n"
            + f'    <Piece NumberOfPoints="{geometry.n_points}" NumberOfCells="{geometry.n_cells}">\n'
            + "      <PointData>\n"
            + point_data
            + "      </PointData>\n"
            + self._geometry_xml
            + "    </Piece>\n  </UnstructuredGrid>\n"
            + '  <AppendedData encoding="raw">\n   _'
        )
        return text.encode("utf-8")

    def _constant_field_data(self) -> str:
        spec = self.spec
        lines = [_string_array("units", [f"{name}={unit}" for name, unit in spec.units.items()])]
        if spec.static:
            lines.append(_string_array("static_arrays", list(spec.static)))
        for name, value in spec.attributes.items():
            if isinstance(value, str):
                lines.append(_string_array(name, [value]))
            else:
                lines.append(_float64_array(name, value))
        return "".join(f"      {line}\n" for line in lines)

    def _units_attribute(self, name: str) -> str:
        unit = self.spec.units.get(name)
        return "" if unit is None else f" units={xml_attribute(unit)}"

    def _compressor_attribute(self) -> str:
        name = COMPRESSOR_NAMES.get(self.spec.compression)
        return "" if name is None else f' compressor="{name}"'
