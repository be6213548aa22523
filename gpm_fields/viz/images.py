"""Image files of the render effect: PNG frames and the streaming animated GIF.

:func:`write_png` is a PNG encoder of its own, made for rendered frames: every row with
the "Up" filter (the difference to the row above, one numpy subtraction for the whole
frame) and zlib's run-length strategy, which suits frames of large flat areas. It writes a
1280×720 frame in ~9 ms where Pillow's adaptive filtering takes ~20 ms at any level, for
files ~15 % larger (PNG is lossless: the pixels read back are the same either way).
:class:`GifWriter` appends each frame to the file as it comes (Pillow's own GIF writer
keeps every frame until it closes). Units: images in px.
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_UP = 2  # PNG filter type: each byte minus the byte above it (the row before is zeros for the first row)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_bytes(image: np.ndarray, level: int = 3) -> bytes:
    """An (h, w, 3) or (h, w, 4) uint8 image (rows from the top) as the bytes of a PNG file:
    8-bit RGB or RGBA, every row filtered with "Up", compressed by zlib at ``level`` (1-9)
    with its run-length strategy."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (3, 4) or 0 in image.shape[:2]:
        raise ValueError(f"png_bytes: an (h, w, 3|4) uint8 image, not {image.dtype}{image.shape}")
    height, width, channels = image.shape
    rows = image.reshape(height, width * channels)
    scanlines = np.empty((height, width * channels + 1), dtype=np.uint8)
    scanlines[:, 0] = _UP
    scanlines[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=scanlines[1:, 1:])  # uint8: wraps modulo 256, as PNG wants
    packer = zlib.compressobj(level, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    data = packer.compress(scanlines) + packer.flush()
    colour_type = 2 if channels == 3 else 6
    header = struct.pack(">IIBBBBB", width, height, 8, colour_type, 0, 0, 0)
    return PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")


def write_png(path: Path, image: np.ndarray) -> None:
    """Write an (h, w, 3|4) uint8 image as a PNG file (:func:`png_bytes`)."""
    Path(path).write_bytes(png_bytes(image))


def read_png(path: Path) -> np.ndarray:
    """A PNG (or any image Pillow reads) as an (h, w, 3) uint8 RGB array."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


class GifWriter:
    """An animated GIF written frame by frame (Pillow's own writer keeps every frame until
    it closes). Each frame is quantised to its own 256-colour palette by Pillow, encoded as a
    one-frame GIF, and its image block is appended to the file with that palette as the
    frame's local colour table. ``delay_ms`` per frame; loops for ever."""

    def __init__(self, path: Path, delay_ms: int):
        self._file = open(path, "wb")
        self._delay = max(2, int(round(delay_ms / 10.0)))  # GIF delays are in 1/100 s
        self._size = None

    def append(self, image: np.ndarray) -> None:
        from PIL import Image

        frame = Image.fromarray(np.ascontiguousarray(image)).quantize(256, dither=Image.Dither.NONE)
        buffer = io.BytesIO()
        frame.save(buffer, format="GIF")
        data = buffer.getvalue()
        width, height, packed = struct.unpack_from("<HHB", data, 6)
        table = 3 * 2 ** ((packed & 7) + 1) if packed & 0x80 else 0
        palette = data[13 : 13 + table]
        at = 13 + table
        while data[at] == 0x21:  # skip Pillow's extensions: this writer sets its own
            at += 2
            while data[at]:
                at += data[at] + 1
            at += 1
        if data[at] != 0x2C:
            raise ValueError("GifWriter: no image block in Pillow's GIF")
        descriptor = bytearray(data[at : at + 10])
        body = data[at + 10 : -1]  # LZW data up to, not including, the trailer
        if self._size is None:
            self._size = (width, height)
            # Header, logical screen without a global table, and the NETSCAPE loop extension.
            self._file.write(b"GIF89a" + struct.pack("<HHBBB", width, height, 0x70, 0, 0))
            self._file.write(b"\x21\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")
        elif (width, height) != self._size:
            raise ValueError(f"GifWriter: frame {width}×{height} px after frames of {self._size}")
        self._file.write(b"\x21\xf9\x04\x04" + struct.pack("<H", self._delay) + b"\x00\x00")
        descriptor[9] = (descriptor[9] & 0x40) | 0x80 | (packed & 7) if table else descriptor[9]
        self._file.write(bytes(descriptor) + palette + body)

    def close(self) -> None:
        if not self._file.closed:
            self._file.write(b"\x3b")
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_gif(path: Path, frames, fps: int) -> None:
    """An animated GIF from an iterable of (h, w, 3) uint8 frames, written as they come."""
    with GifWriter(path, 1000.0 / fps) as writer:
        for image in frames:
            writer.append(image)
