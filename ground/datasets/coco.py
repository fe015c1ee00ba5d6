"""COCO JSON detection files: writing ours, reading ours, CVAT's and Label Studio's.

Written files are plain COCO (``images``, ``annotations``, ``categories``) with the extra per-person
fields this project knows under their own keys (``track_id``, ``distance_m``, ``position_m``,
``height_m``, ``pose``, ``visibility``, ``bbox_full``) and per-image ``recording``, ``frame``, ``t``.
Readers accept category ids starting at 0 or 1, file names with Windows separators or Label
Studio's upload prefixes, CVAT's ``attributes`` (``track_id``), and skip crowd regions.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ground.datasets.image_size import image_size
from ground.datasets.records import Box, Dataset, ImageRecord, LabelFormatError, ObjectLabel, reported_by_path


def to_coco(dataset: Dataset, *, description: str = "") -> dict[str, Any]:
    """A COCO dictionary of ``dataset`` (category id = class index + 1)."""
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    for image_id, rec in enumerate(dataset.images, start=1):
        if rec.width <= 0 or rec.height <= 0:
            raise ValueError(f"{rec.file_name}: image size unknown, cannot write COCO pixel boxes")
        entry: dict[str, Any] = {"id": image_id, "file_name": rec.file_name, "width": rec.width, "height": rec.height}
        if rec.recording:
            entry["recording"] = rec.recording
        if rec.frame >= 0:
            entry["frame"] = rec.frame
        if rec.t is not None:
            entry["t"] = rec.t
        images.append(entry)
        for obj in rec.objects:
            x, y, w, h = obj.box.to_coco_xywh(rec.width, rec.height)
            ann: dict[str, Any] = {
                "id": len(annotations) + 1,
                "image_id": image_id,
                "category_id": obj.category + 1,
                "bbox": [round(x, 6), round(y, 6), round(w, 6), round(h, 6)],
                "area": round(w * h, 6),
                "iscrowd": 0,
                "segmentation": [[round(c, 3) for pt in poly for c in pt] for poly in obj.outline if len(poly) >= 3],
            }
            _put_extras(ann, obj, rec)
            annotations.append(ann)
    return {
        "info": {"description": description or "PanoDock data set", "version": "1"},
        "images": images,
        "annotations": annotations,
        "categories": [{"id": i + 1, "name": n, "supercategory": "person" if n == "person" else ""}
                       for i, n in enumerate(dataset.names)],
    }


def _put_extras(ann: dict[str, Any], obj: ObjectLabel, rec: ImageRecord) -> None:
    if obj.track_id is not None:
        ann["track_id"] = obj.track_id
    if obj.distance is not None:
        ann["distance_m"] = obj.distance
    if obj.north is not None and obj.east is not None:
        ann["position_m"] = [obj.north, obj.east]
    if obj.height_m is not None:
        ann["height_m"] = obj.height_m
    if obj.pose is not None:
        ann["pose"] = obj.pose
    if obj.visibility is not None:
        ann["visibility"] = obj.visibility
    if obj.box_full is not None:
        ann["bbox_full"] = [round(v, 6) for v in obj.box_full.to_coco_xywh(rec.width, rec.height)]


def write_coco(path: str | Path, dataset: Dataset, *, description: str = "") -> Path:
    """Write ``dataset`` as COCO JSON to ``path`` (folders created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(to_coco(dataset, description=description), separators=(",", ":")))
    return p


@reported_by_path
def read_coco(path: str | Path, *, root: str | Path | None = None, split: str = "") -> Dataset:
    """Read a COCO JSON file; image paths are resolved against ``root`` (default: a guess).

    The guess tries the folder of the JSON file and its parent (CVAT puts the JSON under
    ``annotations/`` beside ``images/``).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise FileNotFoundError(f"{p}: no such COCO file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LabelFormatError(p, f"not valid JSON: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("images"), list):
        raise LabelFormatError(p, "not a COCO file: no 'images' list")
    categories = data.get("categories") or []
    if not isinstance(categories, list):
        raise LabelFormatError(p, "'categories' must be a list")
    try:
        cats = sorted(((int(c["id"]), str(c["name"])) for c in categories), key=lambda c: c[0])
    except (KeyError, TypeError, ValueError):
        raise LabelFormatError(p, "every category needs an integer 'id' and a 'name'") from None
    index = {cid: i for i, (cid, _) in enumerate(cats)}
    names = tuple(name for _, name in cats)
    bases = [Path(root)] if root is not None else [p.parent, p.parent.parent]
    by_image: dict[Any, list[dict[str, Any]]] = {}
    for number, ann in enumerate(data.get("annotations") or []):
        if not isinstance(ann, dict) or "image_id" not in ann or "bbox" not in ann:
            raise LabelFormatError(p, f"annotation #{number} lacks 'image_id' or 'bbox'")
        by_image.setdefault(ann["image_id"], []).append(ann)
    known_ids = {img.get("id") for img in data["images"] if isinstance(img, dict)}
    for image_id in by_image:
        if image_id not in known_ids:
            raise LabelFormatError(p, f"annotation refers to image id {image_id!r}, which is not in 'images'")
    images = []
    for number, img in enumerate(data["images"]):
        if not isinstance(img, dict) or "id" not in img or "file_name" not in img:
            raise LabelFormatError(p, f"image #{number} lacks 'id' or 'file_name'")
        file_name, base = _resolve(bases, str(img["file_name"]))
        width, height = int(img.get("width") or 0), int(img.get("height") or 0)
        if (width <= 0 or height <= 0) and (base / file_name).exists():
            width, height = image_size(base / file_name)
        objects = []
        for ann in by_image.get(img["id"], []):
            if ann.get("iscrowd"):
                continue
            objects.append(_object(p, ann, index, width, height, file_name))
        images.append(ImageRecord(
            file_name=file_name, width=width, height=height, objects=tuple(objects),
            recording=str(img.get("recording", "")), frame=int(img.get("frame", -1)),
            t=float(img["t"]) if img.get("t") is not None else None, split=split,
        ))
    used_root = bases[0] if root is not None else _common_base(bases, images)
    return Dataset(names=names, images=tuple(images), root=str(used_root))


def _resolve(bases: Sequence[Path], raw: str) -> tuple[str, Path]:
    """A file name cleaned of separators and upload prefixes, and the base it exists under."""
    name = raw.replace("\\", "/")
    while name.startswith("./"):
        name = name[2:]
    candidates = [name]
    if "/data/upload/" in "/" + name:  # Label Studio: /data/upload/<project>/<file>
        candidates.append("images/" + name.rsplit("/", 1)[-1])
    candidates.append("images/" + name.rsplit("/", 1)[-1])
    for candidate in candidates:
        for base in bases:
            if (base / candidate).exists():
                return candidate, base
    return name.lstrip("/"), bases[0]


def _common_base(bases: Sequence[Path], images: Sequence[ImageRecord]) -> Path:
    for base in bases:
        if any((base / r.file_name).exists() for r in images[:20]):
            return base
    return bases[0]


def _object(
    path: Path, ann: dict[str, Any], index: dict[int, int], width: int, height: int, file_name: str
) -> ObjectLabel:
    bbox = ann["bbox"]
    if not isinstance(bbox, list) or len(bbox) != 4:
        raise LabelFormatError(path, f"annotation {ann.get('id')!r}: bbox must be [x, y, w, h]")
    try:
        x, y, w, h = (float(v) for v in bbox)
        cat = int(ann.get("category_id", 0))
    except (TypeError, ValueError):
        raise LabelFormatError(path, f"annotation {ann.get('id')!r}: bbox and category_id must be numbers") from None
    if cat not in index:
        raise LabelFormatError(path, f"annotation {ann.get('id')!r}: unknown category_id {cat}")
    if w <= 0 or h <= 0:
        raise LabelFormatError(path, f"annotation {ann.get('id')!r}: bbox width and height must be positive")
    if width <= 0 or height <= 0:
        raise LabelFormatError(path, f"image {file_name!r} has no width/height and its file was not found")
    box = Box.from_pixels_xyxy(x, y, x + w, y + h, width, height)
    outline = []
    seg = ann.get("segmentation")
    if isinstance(seg, list):
        for poly in seg:
            if isinstance(poly, list) and len(poly) >= 6 and len(poly) % 2 == 0:
                outline.append(tuple((float(poly[i]), float(poly[i + 1])) for i in range(0, len(poly), 2)))
    attrs = ann.get("attributes") if isinstance(ann.get("attributes"), dict) else {}
    track = ann.get("track_id", attrs.get("track_id"))
    position = ann.get("position_m")
    full = ann.get("bbox_full")
    return ObjectLabel(
        box=box,
        category=index[cat],
        track_id=int(track) if track is not None else None,
        distance=_opt_float(ann.get("distance_m")),
        north=_opt_float(position[0]) if isinstance(position, list) and len(position) == 2 else None,
        east=_opt_float(position[1]) if isinstance(position, list) and len(position) == 2 else None,
        height_m=_opt_float(ann.get("height_m")),
        pose=str(ann["pose"]) if ann.get("pose") is not None else None,
        visibility=_opt_float(ann.get("visibility")),
        box_full=(Box.from_pixels_xyxy(full[0], full[1], full[0] + full[2], full[1] + full[3], width, height)
                  if isinstance(full, list) and len(full) == 4 else None),
        outline=tuple(outline),
    )


def _opt_float(value: object) -> float | None:
    return None if value is None else float(value)  # type: ignore[arg-type]
