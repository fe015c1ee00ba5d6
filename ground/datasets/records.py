"""The in-memory form of a labelled data set, shared by the YOLO and COCO readers and writers.

Boxes are normalised ``(cx, cy, w, h)`` as YOLO and the paper use. Outlines are polygons in
continuous pixel coordinates (see :mod:`panodock.fisheye`), kept when a format carries them (COCO
segmentation) so that augmentations can recompute tight boxes.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass, field, replace

Polygon = tuple[tuple[float, float], ...]


def reported_by_path(reader):
    """Make any unexpected failure of ``reader(path, ...)`` a LabelFormatError naming the file."""

    @functools.wraps(reader)
    def read(path, *args, **kwargs):
        try:
            return reader(path, *args, **kwargs)
        except LabelFormatError:
            raise
        except (TypeError, ValueError, OverflowError, KeyError, AttributeError, IndexError) as exc:
            reason = "not UTF-8 text" if isinstance(exc, UnicodeDecodeError) else f"malformed ({type(exc).__name__}: {exc})"
            raise LabelFormatError(path, reason) from None

    return read


class LabelFormatError(ValueError):
    """A label file that cannot be read: says which file, which line when known, and why."""

    def __init__(self, path: object, reason: str, line: int | None = None) -> None:
        where = f"{path}" if line is None else f"{path}:{line}"
        super().__init__(f"{where}: {reason}")
        self.path = str(path)
        self.line = line
        self.reason = reason


@dataclass(frozen=True)
class Box:
    """A normalised axis-aligned box: centre ``(cx, cy)`` and size ``(w, h)`` as image fractions."""

    cx: float
    cy: float
    w: float
    h: float

    def __post_init__(self) -> None:
        if not (self.w >= 0 and self.h >= 0):
            raise ValueError(f"box width and height must not be negative, got {self.w}, {self.h}")

    @property
    def area(self) -> float:
        """Normalised area ``w * h`` (the paper's near/far split is at 0.0135)."""
        return self.w * self.h

    def to_pixels_xyxy(self, width: int, height: int) -> tuple[float, float, float, float]:
        return (
            (self.cx - self.w / 2) * width, (self.cy - self.h / 2) * height,
            (self.cx + self.w / 2) * width, (self.cy + self.h / 2) * height,
        )

    def to_coco_xywh(self, width: int, height: int) -> tuple[float, float, float, float]:
        x0, y0, x1, y1 = self.to_pixels_xyxy(width, height)
        return (x0, y0, x1 - x0, y1 - y0)

    @classmethod
    def from_pixels_xyxy(cls, x0: float, y0: float, x1: float, y1: float, width: int, height: int) -> Box:
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive to normalise a box, got {width}x{height}")
        return cls((x0 + x1) / 2 / width, (y0 + y1) / 2 / height, (x1 - x0) / width, (y1 - y0) / height)

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.cx, self.cy, self.w, self.h)


@dataclass(frozen=True)
class ObjectLabel:
    """One labelled object (a person) in one image, with what the source knows about it.

    ``category`` is the zero-based class index (YOLO's); ``north`` / ``east`` are pad-frame metres,
    ``distance`` the 2-D ground distance to the camera, ``visibility`` visible over whole mask area.
    """

    box: Box
    category: int = 0
    track_id: int | None = None
    distance: float | None = None
    north: float | None = None
    east: float | None = None
    height_m: float | None = None
    pose: str | None = None
    visibility: float | None = None
    box_full: Box | None = None
    outline: tuple[Polygon, ...] = ()


@dataclass(frozen=True)
class ImageRecord:
    """One image of a data set: its path relative to the data set root, size and objects.

    ``width`` / ``height`` are 0 when neither the labels nor the image tell them.
    """

    file_name: str
    width: int
    height: int
    objects: tuple[ObjectLabel, ...] = ()
    recording: str = ""
    frame: int = -1
    t: float | None = None
    split: str = ""


@dataclass(frozen=True)
class Dataset:
    """A labelled data set: class names (index = category) and its images."""

    names: tuple[str, ...]
    images: tuple[ImageRecord, ...]
    root: str = ""
    extra: dict[str, object] = field(default_factory=dict, compare=False)

    def split(self, name: str) -> tuple[ImageRecord, ...]:
        """The images of one split (``"train"``, ``"val"``, ``"test"``, or ``""`` for unsplit)."""
        return tuple(r for r in self.images if r.split == name)


def keep_classes(dataset: Dataset, wanted: tuple[str, ...] = ("person",)) -> Dataset:
    """Only the objects of classes named in ``wanted`` (case-insensitive), renumbered in its order."""
    lookup = {name.strip().lower(): i for i, name in enumerate(wanted)}
    mapping = {i: lookup[n.strip().lower()] for i, n in enumerate(dataset.names) if n.strip().lower() in lookup}
    if not mapping:
        raise ValueError(f"none of the classes {list(wanted)} is in this data set (it has {list(dataset.names)})")
    images = tuple(
        replace(rec, objects=tuple(
            replace(o, category=mapping[o.category]) for o in rec.objects if o.category in mapping
        ))
        for rec in dataset.images
    )
    return Dataset(tuple(wanted), images, dataset.root, dataset.extra)
