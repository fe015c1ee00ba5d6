"""Camera sources: a V4L2 device, a video file or RTSP stream (OpenCV), an image folder, the renderer.

Every source has ``read() -> CameraFrame | None`` (the next frame, stamped with its capture time on
the pipeline's clock; None when a finite source has ended), ``close()``, and ``camera``: the
calibration the source knows (the renderer's), else None. Live sources are read as fast as they
deliver on their own thread by the pipeline, which keeps only the newest frame; files and folders
are paced at their frame rate when ``realtime`` (so they behave like a camera) or read flat out.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol

from ground.pipeline.types import CameraFrame
from panodock.clock import Clock, RealClock
from panodock.fisheye import FisheyeCamera

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


class SourceError(RuntimeError):
    """A camera source that cannot be opened or read."""


class FrameSource(Protocol):
    name: str
    camera: FisheyeCamera | None
    size: tuple[int, int]  # (width, height) of its frames; (0, 0) when the device does not say

    def read(self) -> CameraFrame | None:
        """The next frame (blocking until it is there); None when the source has ended."""

    def close(self) -> None:
        """Release the device or file."""


class _Pacer:
    """Sleeps so that frames come at ``fps`` (no catching up after a slow read: a camera drops)."""

    def __init__(self, clock: Clock, fps: float | None) -> None:
        self.clock = clock
        self.period = 1.0 / fps if fps else 0.0
        self._next: float | None = None

    def wait(self) -> float:
        now = self.clock.now()
        if self.period <= 0:
            return now
        if self._next is None or self._next < now - self.period:
            self._next = now
        self.clock.sleep_until(self._next)
        t = self._next
        self._next += self.period
        return t


class OpenCVSource:
    """``cv2.VideoCapture`` on a device index or path (V4L2), a video file, or an ``rtsp://`` URL."""

    def __init__(self, spec: str | int, *, clock: Clock | None = None, realtime: bool = True,
                 size: tuple[int, int] | None = None) -> None:
        import cv2

        self._cv2 = cv2
        self.clock = clock or RealClock()
        self.name = str(spec)
        self.camera = None
        index = int(spec) if isinstance(spec, int) or str(spec).isdigit() else None
        self.is_file = index is None and Path(str(spec)).is_file()
        if index is not None:
            cap = cv2.VideoCapture(index, cv2.CAP_V4L2)
        elif str(spec).startswith("/dev/video"):
            cap = cv2.VideoCapture(str(spec), cv2.CAP_V4L2)
        else:
            cap = cv2.VideoCapture(str(spec))
        if not cap.isOpened():
            raise SourceError(f"cannot open video source {spec!r}")
        if size is not None:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
        if not self.is_file:
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # live: keep the driver from queueing old frames
        self.size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self._pacer = _Pacer(self.clock, fps if (self.is_file and realtime and 0 < fps < 1000) else None)
        self._cap = cap
        self._seq = 0

    def read(self) -> CameraFrame | None:
        t = self._pacer.wait() if self.is_file else None
        ok, image = self._cap.read()
        if not ok:
            if self.is_file:
                return None
            raise SourceError(f"{self.name}: the camera returned no frame")
        frame = CameraFrame(self._seq, t if t is not None else self.clock.now(), image)
        self._seq += 1
        return frame

    def close(self) -> None:
        self._cap.release()


class ImageFolderSource:
    """The images of a folder in name order (a recording's ``frames/`` or any folder of stills)."""

    def __init__(self, folder: str | Path, *, fps: float | None = 10.0, loop: bool = False,
                 clock: Clock | None = None, camera: FisheyeCamera | None = None) -> None:
        import cv2

        self._cv2 = cv2
        root = Path(folder)
        if (root / "frames").is_dir():
            root = root / "frames"
        self.files = sorted(p for p in root.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES) if root.is_dir() else []
        if not self.files:
            raise SourceError(f"{folder}: no images ({', '.join(IMAGE_SUFFIXES)}) in it")
        from ground.datasets.image_size import image_size

        self.name = str(folder)
        self.camera = camera
        self.size = image_size(self.files[0])
        self.loop = loop
        self.clock = clock or RealClock()
        self._pacer = _Pacer(self.clock, fps)
        self._index = 0
        self._seq = 0

    def read(self) -> CameraFrame | None:
        if self._index >= len(self.files):
            if not self.loop:
                return None
            self._index = 0
        path = self.files[self._index]
        self._index += 1
        t = self._pacer.wait()
        image = self._cv2.imread(str(path), self._cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(f"{path}: not a readable image")
        frame = CameraFrame(self._seq, t, image)
        self._seq += 1
        return frame

    def close(self) -> None:
        return None


class SyntheticSource:
    """Frames of a rendered recording (``ground.synth``), with their labels, as if from a camera.

    ``prerender`` renders that many frames once and replays them in a loop, so the source costs no
    CPU while the pipeline runs (what a benchmark of the pipeline, not of the renderer, wants).
    ``frames`` bounds the recording (None: two minutes at ``fps``); ``loop`` starts it again at the end.
    """

    def __init__(self, *, seed: int = 0, size: tuple[int, int] = (640, 640), people: tuple[int, int] = (1, 4),
                 fps: float = 15.0, kind: str | None = None, realtime: bool = True, prerender: int = 0,
                 frames: int | None = None, loop: bool = True, clock: Clock | None = None) -> None:
        from ground.synth.renderer import RecordingRenderer
        from ground.synth.scene import plan_recording

        if fps <= 0:
            raise ValueError(f"frame rate must be positive, got {fps}")
        count = int(frames) if frames is not None else int(math.ceil(120 * fps))
        self.plan = plan_recording(f"synthetic{seed}", seed, count, size=size, kind=kind, people=people, fps=fps)
        self.camera = self.plan.camera
        self.size = (self.camera.width, self.camera.height)
        self.name = f"synthetic:{seed}"
        self.clock = clock or RealClock()
        self.loop = loop
        self._renderer = RecordingRenderer(self.plan)
        self._pacer = _Pacer(self.clock, fps if realtime else None)
        self._bank = [self._renderer.render(i) for i in range(min(prerender, count))]
        self._index = 0
        self._seq = 0

    def read(self) -> CameraFrame | None:
        limit = len(self._bank) or self.plan.frames
        if self._index >= limit:
            if not self.loop:
                return None
            self._index = 0
        t = self._pacer.wait()
        rendered = self._bank[self._index] if self._bank else self._renderer.render(self._index)
        self._index += 1
        frame = CameraFrame(self._seq, t, rendered.image, rendered.people, self.camera)
        self._seq += 1
        return frame

    def close(self) -> None:
        return None


def open_source(spec: str, *, clock: Clock | None = None, realtime: bool = True, fps: float | None = None,
                size: tuple[int, int] | None = None) -> FrameSource:
    """A source from a command-line spec (see ``panodock ground --help``).

    ``synthetic[:SEED]``, an image folder, a video file, ``rtsp://...``/``http://...``, a device
    path ``/dev/videoN`` or a device index ``N``.
    """
    if spec.startswith("synthetic"):
        _, _, seed_text = spec.partition(":")
        try:
            seed = int(seed_text) if seed_text else 0
        except ValueError:
            raise SourceError(f"synthetic source seed must be an integer, got {seed_text!r}") from None
        return SyntheticSource(seed=seed, size=size or (640, 640), fps=fps or 15.0, realtime=realtime, clock=clock)
    if Path(spec).is_dir():
        return ImageFolderSource(spec, fps=fps if fps is not None else (10.0 if realtime else None), clock=clock)
    if spec.isdigit() or spec.startswith(("/dev/", "rtsp://", "rtsps://", "http://", "https://")) or Path(spec).is_file():
        return OpenCVSource(spec, clock=clock, realtime=realtime, size=size)
    raise SourceError(f"unknown camera source {spec!r}: not synthetic[:SEED], a folder, a file, a URL or a device")
