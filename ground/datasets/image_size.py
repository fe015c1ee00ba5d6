"""Image sizes from file headers (PNG, JPEG, BMP), without decoding the pixels."""

from __future__ import annotations

import struct
from pathlib import Path

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


def image_size(path: str | Path) -> tuple[int, int]:
    """``(width, height)`` of an image file; raises ValueError when it cannot tell."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            head = fh.read(32)
            if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
                w, h = struct.unpack(">II", head[16:24])
                return int(w), int(h)
            if head[:2] == b"BM" and len(head) >= 26:
                w, h = struct.unpack("<ii", head[18:26])
                return int(w), abs(int(h))
            if head[:2] == b"\xff\xd8":
                fh.seek(2)
                return _jpeg_size(fh, p)
    except OSError as exc:
        raise ValueError(f"{p}: cannot read image: {exc.strerror or exc}") from exc
    return _decode_size(p)


def _jpeg_size(fh, path: Path) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    while True:
        byte = fh.read(1)
        while byte and byte != b"\xff":
            byte = fh.read(1)
        while byte == b"\xff":
            byte = fh.read(1)
        if not byte:
            raise ValueError(f"{path}: truncated JPEG (no frame header)")
        marker = byte[0]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
            continue
        length_bytes = fh.read(2)
        if len(length_bytes) < 2:
            raise ValueError(f"{path}: truncated JPEG segment")
        (length,) = struct.unpack(">H", length_bytes)
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            data = fh.read(5)
            if len(data) < 5:
                raise ValueError(f"{path}: truncated JPEG frame header")
            h, w = struct.unpack(">HH", data[1:5])
            return int(w), int(h)
        fh.seek(length - 2, 1)


def _decode_size(path: Path) -> tuple[int, int]:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: not an image that can be read")
    return int(img.shape[1]), int(img.shape[0])
