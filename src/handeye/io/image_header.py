"""An image file's size read from its header, before any decoder runs.

A decoder allocates what the header says: a 20000 x 20000 PNG of 1.2 MB on disk decodes to
400 MB (and several GB through detection), so the size is checked against
:func:`handeye.limits.max_image_pixels` first (:func:`check_image_header`). Read here, by the
file's signature as OpenCV chooses its decoder (not by the suffix): PNG (IHDR), JPEG (the start
of frame, after at most :data:`_JPEG_MAX_SEGMENTS` segments), BMP, TIFF and BigTIFF (the first
page's tags, the page OpenCV reads), PBM / PGM / PPM, PAM and PFM, WebP (VP8, VP8L, VP8X), GIF,
Sun raster and Radiance HDR. A file whose size cannot be read this way (another format, or a
header cut short) is refused as unreadable: it is never handed to a decoder unchecked.
"""

from __future__ import annotations

import io
import re
import struct
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from handeye.errors import DatasetError, HandEyeError
from handeye.limits import check_image_pixels

__all__ = ["FORMATS", "PNG_SIGNATURE", "check_image_header", "image_size", "jpeg_size", "png_size"]

#: What an unreadable header's message lists.
FORMATS = "PNG, JPEG, BMP, TIFF, PNM/PAM/PFM, WebP, GIF, Sun raster or Radiance HDR"

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: JPEG start-of-frame markers (SOF0-SOF15 but DHT, JPG and DAC), whose segment holds the size.
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
#: JPEG markers without a length (TEM, RST0-7).
_JPEG_STANDALONE = frozenset({0x01, *range(0xD0, 0xD8)})
#: Segments read before a JPEG's start of frame (EXIF, ICC, thumbnails: a handful in practice).
_JPEG_MAX_SEGMENTS = 64
#: Bytes of a text header read (PNM, PAM, PFM, Radiance HDR); theirs take a few dozen.
_TEXT_HEADER_BYTES = 4096

Size = tuple[int, int]


def png_size(fh: BinaryIO) -> Size | None:
    """(width, height) from a PNG's IHDR chunk, or None."""
    head = fh.read(24)
    if len(head) < 24 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return int(width), int(height)


def jpeg_size(fh: BinaryIO) -> Size | None:
    """(width, height) from a JPEG's start-of-frame segment, the segments before it skipped by
    their lengths, or None."""
    if fh.read(2) != b"\xff\xd8":
        return None
    for _ in range(_JPEG_MAX_SEGMENTS):
        marker = _jpeg_marker(fh)
        if marker is None or marker in (0xD9, 0xDA):  # end of image, start of scan: no frame
            return None
        if marker in _JPEG_STANDALONE:
            continue
        body = fh.read(2)
        if len(body) < 2:
            return None
        if marker in _JPEG_SOF:
            frame = fh.read(5)  # precision, height, width
            if len(frame) < 5:
                return None
            height, width = struct.unpack(">HH", frame[1:5])
            return int(width), int(height)
        fh.seek(struct.unpack(">H", body)[0] - 2, io.SEEK_CUR)
    return None


def _jpeg_marker(fh: BinaryIO) -> int | None:
    """The next marker's code (0xFF fill bytes skipped), or None where none stands."""
    if fh.read(1) != b"\xff":
        return None
    for _ in range(_TEXT_HEADER_BYTES):
        code = fh.read(1)
        if not code:
            return None
        if code != b"\xff":
            return code[0]
    return None


def _bmp_size(fh: BinaryIO) -> Size | None:
    head = fh.read(26)
    if len(head) < 26 or head[:2] != b"BM":
        return None
    if struct.unpack("<I", head[14:18])[0] == 12:  # BITMAPCOREHEADER: 16-bit sizes
        width, height = struct.unpack("<HH", head[18:22])
    else:
        width, height = struct.unpack("<ii", head[18:26])
    return abs(int(width)), abs(int(height))  # a negative height is a top-down bitmap


def _tiff_size(fh: BinaryIO) -> Size | None:
    head = fh.read(16)
    order = {b"II": "<", b"MM": ">"}.get(head[:2])
    if order is None or len(head) < 8:
        return None
    version = struct.unpack(order + "H", head[2:4])[0]
    if version == 42:  # classic: 2-byte entry count, 12-byte entries, 4-byte values
        ifd, count_fmt, entry, offset = struct.unpack(order + "I", head[4:8])[0], "H", 12, 8
    elif version == 43 and len(head) == 16:  # BigTIFF: 8-byte count, 20-byte entries
        ifd, count_fmt, entry, offset = struct.unpack(order + "Q", head[8:16])[0], "Q", 20, 12
    else:
        return None
    fh.seek(ifd)
    raw = fh.read(struct.calcsize(count_fmt))
    if len(raw) < struct.calcsize(count_fmt):
        return None
    n = min(struct.unpack(order + count_fmt, raw)[0], 4096)
    tags = _tiff_tags(fh.read(n * entry), order, entry, offset)
    if 256 not in tags or 257 not in tags:
        return None
    return tags[256], tags[257]


def _tiff_tags(data: bytes, order: str, entry: int, offset: int) -> dict[int, int]:
    """ImageWidth (256) and ImageLength (257) of an IFD's entries (SHORT or LONG values)."""
    out = {}
    for k in range(0, len(data) - entry + 1, entry):
        tag, kind = struct.unpack(order + "HH", data[k : k + 4])
        value = data[k + offset : k + offset + 4]
        if tag in (256, 257) and kind in (3, 4):
            out[tag] = struct.unpack(order + ("H" if kind == 3 else "I"), value[: 2 * kind - 4])[0]
    return out


def _gif_size(fh: BinaryIO) -> Size | None:
    head = fh.read(10)
    if len(head) < 10 or head[:6] not in (b"GIF87a", b"GIF89a"):
        return None
    width, height = struct.unpack("<HH", head[6:10])
    return int(width), int(height)


def _webp_size(fh: BinaryIO) -> Size | None:
    head = fh.read(30)
    if len(head) < 30 or head[:4] != b"RIFF" or head[8:12] != b"WEBP":
        return None
    kind, body = head[12:16], head[20:30]
    if kind == b"VP8 " and body[3:6] == b"\x9d\x01\x2a":
        width, height = struct.unpack("<HH", body[6:10])
        return width & 0x3FFF, height & 0x3FFF
    if kind == b"VP8L" and body[0] == 0x2F:
        bits = int.from_bytes(body[1:5], "little")
        return (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if kind == b"VP8X":
        return int.from_bytes(body[4:7], "little") + 1, int.from_bytes(body[7:10], "little") + 1
    return None


def _sun_size(fh: BinaryIO) -> Size | None:
    head = fh.read(12)
    if len(head) < 12 or head[:4] != b"\x59\xa6\x6a\x95":
        return None
    width, height = struct.unpack(">II", head[4:12])
    return int(width), int(height)


def _pnm_size(fh: BinaryIO) -> Size | None:
    text = fh.read(_TEXT_HEADER_BYTES).decode("latin-1")
    if re.match(r"P[1-6]\s|P[Ff]\s", text):  # PBM/PGM/PPM and PFM: magic, width, height
        tokens = re.sub(r"#[^\n]*", " ", text).split()
        if len(tokens) >= 3 and tokens[1].isdigit() and tokens[2].isdigit():
            return int(tokens[1]), int(tokens[2])
        return None
    if text.startswith("P7\n"):  # PAM: WIDTH and HEIGHT lines before ENDHDR
        width = re.search(r"^WIDTH\s+(\d+)\s*$", text, re.M)
        height = re.search(r"^HEIGHT\s+(\d+)\s*$", text, re.M)
        if width and height:
            return int(width.group(1)), int(height.group(1))
    return None


def _hdr_size(fh: BinaryIO) -> Size | None:
    text = fh.read(_TEXT_HEADER_BYTES).decode("latin-1")
    if not text.startswith(("#?RADIANCE", "#?RGBE")):
        return None
    found = re.search(r"\n\n([-+])Y (\d+) ([-+])X (\d+)\n", text)
    return (int(found.group(4)), int(found.group(2))) if found else None


_READERS: tuple[Callable[[BinaryIO], Size | None], ...] = (
    png_size,
    jpeg_size,
    _bmp_size,
    _tiff_size,
    _gif_size,
    _webp_size,
    _sun_size,
    _pnm_size,
    _hdr_size,
)


def image_size(source: str | Path | bytes) -> Size | None:
    """(width, height) in pixels of an image file (a path) or an encoded image (its bytes),
    read from the header alone (see the module docstring for the formats), else None."""
    with _open(source) as fh:
        for reader in _READERS:
            fh.seek(0)
            try:
                size = reader(fh)
            except (OSError, ValueError, struct.error):  # a seek past the end, a cut header
                size = None
            if size is not None:
                return size
    return None


def _open(source: str | Path | bytes) -> BinaryIO:
    if isinstance(source, bytes | bytearray | memoryview):
        return io.BytesIO(bytes(source))
    return Path(source).open("rb")


def check_image_header(
    source: str | Path | bytes, name: str, error: type[HandEyeError] = DatasetError
) -> Size:
    """The (width, height) of an image file or encoded image from its header, checked against
    the pixel limit before anything decodes it; ``name`` names it in the messages.

    Raises
    ------
    ResourceLimitError
        More pixels than :func:`handeye.limits.max_image_pixels` (the message says how to raise
        the limit).
    DatasetError
        A header whose size cannot be read (``"<name>: unreadable image (not a PNG, ...)"``);
        ``error`` is raised instead when given (:func:`handeye.vision.read_image`'s
        DetectionError).
    """
    size = image_size(source)
    if size is None:
        raise error(
            f"{name}: unreadable image (not a {FORMATS} file whose size can be read from its "
            "header before decoding; convert it to PNG)"
        )
    check_image_pixels(name, *size)
    return size
