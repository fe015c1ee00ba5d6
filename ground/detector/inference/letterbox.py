"""Letterboxing: resize keeping the aspect ratio, pad to the network's input, and undo it for boxes.

``letterbox(image, (h, w))`` scales by ``r = min(h / H, w / W)`` and pads equally on both sides
with grey (114). ``Letterbox.to_original`` maps corner boxes from input pixels back to the
original image's pixels (clipped to it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PAD_VALUE = 114


@dataclass(frozen=True)
class Letterbox:
    """How an image was fitted: scale, left/top padding, original and input sizes (w, h)."""

    scale: float
    pad_x: float
    pad_y: float
    original_wh: tuple[int, int]
    input_wh: tuple[int, int]

    def to_input(self, boxes_xyxy: NDArray[np.floating]) -> NDArray[np.float64]:
        b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
        b[:, [0, 2]] = b[:, [0, 2]] * self.scale + self.pad_x
        b[:, [1, 3]] = b[:, [1, 3]] * self.scale + self.pad_y
        return b

    def to_original(self, boxes_xyxy: NDArray[np.floating], *, clip: bool = True) -> NDArray[np.float64]:
        b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
        b[:, [0, 2]] = (b[:, [0, 2]] - self.pad_x) / self.scale
        b[:, [1, 3]] = (b[:, [1, 3]] - self.pad_y) / self.scale
        if clip:
            w, h = self.original_wh
            b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0, w)
            b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0, h)
        return b


def fit(original_wh: tuple[int, int], input_wh: tuple[int, int]) -> Letterbox:
    """The letterbox geometry alone (no pixels)."""
    w0, h0 = original_wh
    w, h = input_wh
    if min(w0, h0, w, h) <= 0:
        raise ValueError(f"sizes must be positive, got original {original_wh} and input {input_wh}")
    r = min(w / w0, h / h0)
    nw, nh = int(round(w0 * r)), int(round(h0 * r))
    return Letterbox(r, float((w - nw) // 2), float((h - nh) // 2), (w0, h0), (w, h))


def letterbox(image: NDArray[np.uint8], input_hw: tuple[int, int]) -> tuple[NDArray[np.uint8], Letterbox]:
    """The image resized and padded to ``input_hw`` (height, width), and its geometry."""
    import cv2

    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got shape {image.shape}")
    h0, w0 = image.shape[:2]
    h, w = input_hw
    lb = fit((w0, h0), (w, h))
    nw, nh = int(round(w0 * lb.scale)), int(round(h0 * lb.scale))
    if (nw, nh) != (w0, h0):
        interp = cv2.INTER_AREA if lb.scale < 1 else cv2.INTER_LINEAR
        image = cv2.resize(image, (nw, nh), interpolation=interp)
    left = int(np.floor(lb.pad_x))
    top = int(np.floor(lb.pad_y))
    out = np.full((h, w, 3), PAD_VALUE, dtype=np.uint8)
    out[top:top + nh, left:left + nw] = image
    # the pixels sit at whole-pixel offsets; record exactly those
    return out, Letterbox(lb.scale, float(left), float(top), lb.original_wh, lb.input_wh)


def to_tensor_layout(images: list[NDArray[np.uint8]]) -> NDArray[np.float32]:
    """BGR ``(H, W, 3)`` uint8 images to an RGB ``(N, 3, H, W)`` float32 batch in ``[0, 1]``."""
    batch = np.stack([im[:, :, ::-1] for im in images]).astype(np.float32) / 255.0
    return np.ascontiguousarray(batch.transpose(0, 3, 1, 2))
