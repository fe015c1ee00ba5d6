"""The picture of one frame for the page: downscaled, JPEG-encoded, with its boxes as an overlay.

Runs on the web server's worker thread, never on the pipeline's (OpenCV releases the GIL while it
resizes and encodes). Boxes are drawn by the page over the picture, so the overlay carries them in
the downscaled picture's pixels.
"""

from __future__ import annotations

from ground.web.feed import Jpeg, RawFrame
from ground.web.view_model import camera_overlay

DEFAULT_WIDTH = 480
DEFAULT_QUALITY = 70


def encode(raw: RawFrame, seq: int, *, width: int = DEFAULT_WIDTH, quality: int = DEFAULT_QUALITY) -> Jpeg:
    """``raw`` at most ``width`` pixels wide as a JPEG, with its overlay."""
    import cv2

    image = raw.image
    h, w = image.shape[:2]
    scale = min(1.0, width / float(w)) if w else 1.0
    if scale < 1.0:
        image = cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", image, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise ValueError("OpenCV could not encode the frame as JPEG")
    overlay = camera_overlay(raw.processed, raw.camera, scale) if raw.processed is not None else {"boxes": []}
    return Jpeg(seq, data.tobytes(), overlay, image.shape[1], image.shape[0])
