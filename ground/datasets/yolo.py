"""YOLO txt data sets: ``images/<split>/``, ``labels/<split>/`` and a data YAML.

Writing produces the Ultralytics layout (also what YOLOv7 reads). Reading accepts that layout, a
data YAML whose splits are folders, image lists or lists of either, CVAT's "YOLO 1.1" export
(``obj.data``, ``obj.names``, ``train.txt``, labels beside the images), Label Studio's YOLO export
(``classes.txt``, flat ``images/`` and ``labels/``) and any folder with ``images/`` and ``labels/``.
A label line is ``class cx cy w h`` (normalised), optionally followed by a confidence, or
``class x1 y1 x2 y2 ...`` (a polygon, as segmentation exports write), whose tight box is used.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import yaml

from ground.datasets.image_size import IMAGE_SUFFIXES, image_size
from ground.datasets.records import Box, Dataset, ImageRecord, LabelFormatError, ObjectLabel

SPLITS = ("train", "val", "test")
_TOLERANCE = 1e-3  # how far outside [0, 1] a coordinate may stray before it is an error


def label_path_for(image_path: str | Path) -> Path:
    """The label file of an image: the last ``images`` folder becomes ``labels``, suffix ``.txt``."""
    p = Path(image_path)
    parts = list(p.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == "images":
            parts[i] = "labels"
            return Path(*parts).with_suffix(".txt")
    return p.with_suffix(".txt")


def format_label_lines(objects: Iterable[ObjectLabel]) -> str:
    """The text of a YOLO label file (8 decimals, enough to read back within 1e-8)."""
    lines = []
    for obj in objects:
        b = obj.box
        lines.append(f"{obj.category} {b.cx:.8f} {b.cy:.8f} {b.w:.8f} {b.h:.8f}")
    return "".join(line + "\n" for line in lines)


def write_labels(root: str | Path, records: Iterable[ImageRecord]) -> int:
    """Write the label file of each record (``file_name`` relative to ``root``); returns how many."""
    root = Path(root)
    count = 0
    for rec in records:
        path = root / label_path_for(rec.file_name)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(format_label_lines(rec.objects))
        count += 1
    return count


def write_data_yaml(root: str | Path, names: Sequence[str], splits: Sequence[str]) -> Path:
    """``data.yaml`` for the splits present; ``val`` falls back to ``test`` when there is none."""
    root = Path(root)
    data: dict[str, object] = {"path": str(root.resolve())}
    for split in splits:
        data[split] = f"images/{split}"
    if "val" not in splits and "test" in splits:
        data["val"] = "images/test"
    data["nc"] = len(names)
    data["names"] = list(names)
    path = root / "data.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ---------------------------------------------------------------------- reading
def parse_label_text(
    text: str, path: str | Path, *, n_classes: int | None = None, size: tuple[int, int] = (0, 0)
) -> tuple[ObjectLabel, ...]:
    """Objects of one YOLO label file; raises :class:`LabelFormatError` naming the file and line."""
    objects = []
    width, height = size
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.replace(",", " ").split()
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise LabelFormatError(path, f"not a number in {line!r}", number) from None
        if not all(math.isfinite(v) for v in values):
            raise LabelFormatError(path, f"non-finite value in {line!r}", number)
        cls = values[0]
        if cls != int(cls) or cls < 0:
            raise LabelFormatError(path, f"class must be a non-negative integer, got {fields[0]!r}", number)
        if n_classes is not None and int(cls) >= n_classes:
            raise LabelFormatError(path, f"class {int(cls)} but only {n_classes} class name(s)", number)
        coords = values[1:]
        outline: tuple[tuple[tuple[float, float], ...], ...] = ()
        if len(coords) in (4, 5):
            cx, cy, w, h = coords[:4]
            if w <= 0 or h <= 0:
                raise LabelFormatError(path, f"box width and height must be positive in {line!r}", number)
            x0, y0, x1, y1 = cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2
        elif len(coords) >= 6 and len(coords) % 2 == 0:
            xs, ys = coords[0::2], coords[1::2]
            x0, y0, x1, y1 = min(xs), min(ys), max(xs), max(ys)
            if x1 <= x0 or y1 <= y0:
                raise LabelFormatError(path, "polygon has no area", number)
            if width > 0 and height > 0:
                outline = (tuple((x * width, y * height) for x, y in zip(xs, ys)),)
        else:
            raise LabelFormatError(
                path, f"expected 'class cx cy w h' or a polygon, got {len(fields)} fields", number
            )
        if min(x0, y0) < -_TOLERANCE or max(x1, y1) > 1 + _TOLERANCE:
            raise LabelFormatError(path, f"coordinates outside the image (not normalised?) in {line!r}", number)
        x0, y0, x1, y1 = (min(max(v, 0.0), 1.0) for v in (x0, y0, x1, y1))
        box = Box((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0) if len(coords) >= 6 else Box(
            *_clip_box(coords[0], coords[1], coords[2], coords[3])
        )
        objects.append(ObjectLabel(box=box, category=int(cls), outline=outline))
    return tuple(objects)


def _clip_box(cx: float, cy: float, w: float, h: float) -> tuple[float, float, float, float]:
    x0, y0 = max(cx - w / 2, 0.0), max(cy - h / 2, 0.0)
    x1, y1 = min(cx + w / 2, 1.0), min(cy + h / 2, 1.0)
    if (x0, y0, x1, y1) == (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2):
        return (cx, cy, w, h)  # untouched: keep the written numbers exactly
    return ((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)


def read_label_file(
    path: str | Path, *, n_classes: int | None = None, size: tuple[int, int] = (0, 0)
) -> tuple[ObjectLabel, ...]:
    """Objects of a label file; a missing file means an image with no objects."""
    p = Path(path)
    if not p.exists():
        return ()
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise LabelFormatError(p, "not a text file") from None
    return parse_label_text(text, p, n_classes=n_classes, size=size)


def read_yolo(path: str | Path, *, names: Sequence[str] | None = None) -> Dataset:
    """Read a YOLO data set from a data YAML, a CVAT ``obj.data`` or a folder (see module doc)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or folder")
    if p.is_file():
        if p.suffix in (".yaml", ".yml"):
            return _read_yaml(p, names)
        if p.name == "obj.data":
            return _read_darknet(p, names)
        raise LabelFormatError(p, "expected a data YAML, obj.data or a folder")
    for candidate in ("data.yaml", "dataset.yaml", "data.yml"):
        if (p / candidate).is_file():
            return _read_yaml(p / candidate, names)
    if (p / "obj.data").is_file():
        return _read_darknet(p / "obj.data", names)
    class_names = tuple(names) if names else _names_file(p)
    images: list[ImageRecord] = []
    splits = [s for s in SPLITS if (p / "images" / s).is_dir()]
    if splits:
        for split in splits:
            images += _records_from_dir(p, p / "images" / split, class_names, split)
    elif (p / "images").is_dir() or (p / "labels").is_dir() and not (p / "frames").is_dir():
        images = _records_from_dir(p, p / "images", class_names, "")
    elif (p / "frames").is_dir():  # a recording folder, labels beside the frames or in labels/
        images = _records_from_dir(p, p / "frames", class_names, "")
    else:
        raise LabelFormatError(p, "no data.yaml, obj.data, images/ and labels/, or frames/ found")
    return Dataset(names=class_names or _names_from_ids(images), images=tuple(images), root=str(p))


def _names_file(root: Path) -> tuple[str, ...]:
    for candidate in ("classes.txt", "obj.names", "classes.names"):
        f = root / candidate
        if f.is_file():
            return tuple(line.strip() for line in f.read_text(encoding="utf-8-sig").splitlines() if line.strip())
    return ()


def _names_from_ids(images: Sequence[ImageRecord]) -> tuple[str, ...]:
    top = max((o.category for r in images for o in r.objects), default=0)
    return ("person",) if top == 0 else tuple(f"class{i}" for i in range(top + 1))


def _read_yaml(path: Path, names: Sequence[str] | None) -> Dataset:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8-sig"))
    except yaml.YAMLError as exc:
        raise LabelFormatError(path, f"not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise LabelFormatError(path, "a data YAML must be a mapping")
    root = path.parent
    if isinstance(data.get("path"), str) and data["path"]:
        given = Path(data["path"])
        root = given if given.is_absolute() and given.is_dir() else (path.parent / given)
        if not root.is_dir():
            root = path.parent  # a moved data set: its YAML still names the old absolute path
    class_names: tuple[str, ...]
    raw_names = data.get("names")
    if names:
        class_names = tuple(names)
    elif isinstance(raw_names, dict):
        class_names = tuple(str(raw_names[k]) for k in sorted(raw_names, key=int))
    elif isinstance(raw_names, list):
        class_names = tuple(str(n) for n in raw_names)
    elif "nc" in data:
        class_names = tuple(f"class{i}" for i in range(int(data["nc"])))
    else:
        class_names = ()
    images: list[ImageRecord] = []
    seen: set[str] = set()
    for split in ("train", "test", "val"):  # a val that repeats test keeps the name test
        entries = data.get(split)
        if entries is None:
            continue
        for entry in entries if isinstance(entries, list) else [entries]:
            target = root / str(entry)
            for rec in _records_from_entry(root, target, class_names, split, path):
                if rec.file_name in seen:  # val pointing at test: keep the first split only
                    continue
                seen.add(rec.file_name)
                images.append(rec)
    return Dataset(names=class_names or _names_from_ids(images), images=tuple(images), root=str(root))


def _records_from_entry(
    root: Path, target: Path, names: tuple[str, ...], split: str, source: Path
) -> list[ImageRecord]:
    if target.is_dir():
        return _records_from_dir(root, target, names, split)
    if target.is_file() and target.suffix == ".txt":
        return _records_from_list(root, target, names, split)
    raise LabelFormatError(source, f"split {split!r} points at {target}, which is neither a folder nor an image list")


def _records_from_dir(root: Path, folder: Path, names: tuple[str, ...], split: str) -> list[ImageRecord]:
    files = sorted(f for f in folder.rglob("*") if f.suffix.lower() in IMAGE_SUFFIXES) if folder.is_dir() else []
    if not files:  # labels without their images (an export that left the images out)
        label_dir = label_path_for(folder / "x.jpg").parent
        return [
            _record(root, (folder / lbl.relative_to(label_dir)).with_suffix(".jpg"), lbl, names, split)
            for lbl in sorted(label_dir.rglob("*.txt"))
        ] if label_dir.is_dir() else []
    return [_record(root, f, _find_label(f, root), names, split) for f in files]


def _records_from_list(root: Path, listing: Path, names: tuple[str, ...], split: str) -> list[ImageRecord]:
    out = []
    for line in listing.read_text(encoding="utf-8-sig").splitlines():
        entry = line.strip()
        if not entry:
            continue
        image = _resolve_listed(root, listing.parent, entry)
        out.append(_record(root, image, _find_label(image, root), names, split))
    return out


def _resolve_listed(root: Path, base: Path, entry: str) -> Path:
    p = Path(entry.replace("\\", "/"))
    candidates = [p] if p.is_absolute() else [root / p, base / p]
    if p.parts and p.parts[0] == "data":  # darknet lists start with data/
        candidates += [root / Path(*p.parts[1:]), base / Path(*p.parts[1:])]
    for c in candidates:
        if c.exists() or label_path_for(c).exists() or c.with_suffix(".txt").exists():
            return c
    return candidates[-1]


def _find_label(image: Path, root: Path) -> Path:
    """The label beside the image, in the mirrored labels/ folder, or in the root's labels/."""
    mirrored = label_path_for(image)
    candidates = [mirrored, image.with_suffix(".txt"), root / "labels" / image.with_suffix(".txt").name]
    for c in candidates:
        if c.exists():
            return c
    return mirrored


def _record(root: Path, image: Path, label: Path, names: tuple[str, ...], split: str) -> ImageRecord:
    size = (0, 0)
    if image.exists():
        size = image_size(image)
    objects = read_label_file(label, n_classes=len(names) if names else None, size=size)
    try:
        rel = image.relative_to(root).as_posix()
    except ValueError:
        rel = image.as_posix()
    return ImageRecord(file_name=rel, width=size[0], height=size[1], objects=objects, split=split)


def _read_darknet(path: Path, names: Sequence[str] | None) -> Dataset:
    """CVAT "YOLO 1.1": ``obj.data`` (key = value), ``obj.names``, ``train.txt`` / ``valid.txt``."""
    root = path.parent
    entries: dict[str, str] = {}
    for number, line in enumerate(path.read_text(encoding="utf-8-sig").splitlines(), start=1):
        if not line.strip() or line.strip().startswith("#"):
            continue
        if "=" not in line:
            raise LabelFormatError(path, f"expected 'key = value', got {line.strip()!r}", number)
        key, value = line.split("=", 1)
        entries[key.strip()] = value.strip()
    names_path = _resolve_listed(root, root, entries.get("names", "obj.names"))
    class_names = tuple(names) if names else (
        tuple(n.strip() for n in names_path.read_text(encoding="utf-8-sig").splitlines() if n.strip())
        if names_path.is_file() else ()
    )
    images: list[ImageRecord] = []
    for key, split in (("train", "train"), ("valid", "val"), ("test", "test")):
        if key in entries:
            listing = _resolve_listed(root, root, entries[key])
            if not listing.is_file():
                raise LabelFormatError(path, f"{key} list {listing} does not exist")
            images += _records_from_list(root, listing, class_names, split)
    return Dataset(names=class_names or _names_from_ids(images), images=tuple(images), root=str(root))
