"""YOLO and COCO: our exports load back identically; CVAT / Label Studio layouts; bad files."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from ground.datasets.coco import read_coco, write_coco
from ground.datasets.image_size import image_size
from ground.datasets.records import Box, Dataset, ImageRecord, LabelFormatError, ObjectLabel
from ground.datasets.yolo import label_path_for, parse_label_text, read_yolo, write_data_yaml, write_labels


def _dataset(tmp: Path) -> Dataset:
    rng = np.random.default_rng(0)
    records = []
    for split in ("train", "test"):
        for i in range(3):
            name = f"images/{split}/f{i}.png"
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(tmp / name), np.zeros((48, 64, 3), np.uint8))
            objs = tuple(
                ObjectLabel(
                    box=Box(float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.2, 0.8)),
                            float(rng.uniform(0.05, 0.3)), float(rng.uniform(0.05, 0.3))),
                    track_id=k + 1, distance=float(rng.uniform(0.5, 6)), north=1.5, east=-0.25,
                    height_m=1.8, pose="walking", visibility=0.75,
                )
                for k in range(i)  # 0, 1 and 2 objects: an empty label file too
            )
            records.append(ImageRecord(name, 64, 48, objs, recording=f"r{split}", frame=i, t=i / 10, split=split))
    return Dataset(("person",), tuple(records), str(tmp))


def _boxes(ds: Dataset) -> dict[str, list[tuple[float, ...]]]:
    return {r.file_name: [o.box.as_tuple() + (o.category,) for o in r.objects] for r in ds.images}


def test_yolo_and_coco_exports_load_back_identically(tmp_path: Path) -> None:
    ds = _dataset(tmp_path)
    write_labels(tmp_path, ds.images)
    write_data_yaml(tmp_path, ds.names, ["train", "test"])
    for split in ("train", "test"):
        write_coco(tmp_path / "annotations" / f"{split}.json", Dataset(ds.names, ds.split(split)))
    yolo = read_yolo(tmp_path)
    coco = {s: read_coco(tmp_path / "annotations" / f"{s}.json", split=s) for s in ("train", "test")}
    assert yolo.names == ("person",) and coco["train"].names == ("person",)
    assert [r.file_name for r in yolo.images] == [r.file_name for r in ds.images]
    assert [r.split for r in yolo.images] == [r.split for r in ds.images]
    want = _boxes(ds)
    from_coco = {**_boxes(coco["train"]), **_boxes(coco["test"])}
    for name, boxes in want.items():
        np.testing.assert_allclose(np.array(_boxes(yolo)[name]).reshape(-1, 5), np.array(boxes).reshape(-1, 5), atol=1e-8)
        np.testing.assert_allclose(np.array(from_coco[name]).reshape(-1, 5), np.array(boxes).reshape(-1, 5), atol=1e-8)
    # COCO keeps everything else we know
    back = {r.file_name: r for r in coco["train"].images + coco["test"].images}
    for rec in ds.images:
        got = back[rec.file_name]
        assert (got.width, got.height, got.recording, got.frame, got.t) == (64, 48, rec.recording, rec.frame, rec.t)
        for a, b in zip(got.objects, rec.objects):
            assert (a.track_id, a.distance, a.north, a.east, a.height_m, a.pose, a.visibility) == (
                b.track_id, b.distance, b.north, b.east, b.height_m, b.pose, b.visibility)


def test_label_path_mirrors_the_last_images_folder() -> None:
    assert label_path_for("ds/images/train/a.jpg") == Path("ds/labels/train/a.txt")
    assert label_path_for("images/x/images/b.png") == Path("images/x/labels/b.txt")
    assert label_path_for("obj_train_data/c.jpg") == Path("obj_train_data/c.txt")


def test_reads_a_cvat_yolo_1_1_export(tmp_path: Path) -> None:
    (tmp_path / "obj_train_data").mkdir()
    (tmp_path / "obj.names").write_text("person\n")
    (tmp_path / "obj.data").write_text("classes = 1\ntrain = data/train.txt\nnames = data/obj.names\nbackup = backup/\n")
    (tmp_path / "train.txt").write_text("data/obj_train_data/frame_000000.jpg\ndata/obj_train_data/frame_000001.jpg\n")
    cv2.imwrite(str(tmp_path / "obj_train_data" / "frame_000000.jpg"), np.zeros((40, 80, 3), np.uint8))
    (tmp_path / "obj_train_data" / "frame_000000.txt").write_text("0 0.500000 0.250000 0.100000 0.200000\n")
    (tmp_path / "obj_train_data" / "frame_000001.txt").write_text("")  # image left out of the export
    ds = read_yolo(tmp_path)
    assert ds.names == ("person",)
    first, second = ds.images
    assert first.file_name == "obj_train_data/frame_000000.jpg" and (first.width, first.height) == (80, 40)
    assert first.objects[0].box == Box(0.5, 0.25, 0.1, 0.2)
    assert second.objects == () and second.width == 0


def test_reads_a_label_studio_yolo_export_with_polygons_and_scores(tmp_path: Path) -> None:
    (tmp_path / "images").mkdir()
    (tmp_path / "labels").mkdir()
    (tmp_path / "classes.txt").write_text("Person\nbag\n")
    (tmp_path / "notes.json").write_text("{}")
    cv2.imwrite(str(tmp_path / "images" / "1f2e3d4c-pad.jpg"), np.zeros((100, 200, 3), np.uint8))
    (tmp_path / "labels" / "1f2e3d4c-pad.txt").write_text(
        "0 0.5 0.5 0.2 0.4 0.93\n"  # with a confidence
        "1 0.1 0.1 0.3 0.1 0.2 0.4\n"  # a polygon
    )
    ds = read_yolo(tmp_path)
    assert ds.names == ("Person", "bag")
    (rec,) = ds.images
    box_a, box_b = rec.objects
    assert box_a.box == Box(0.5, 0.5, 0.2, 0.4)
    assert box_b.category == 1
    assert box_b.box.as_tuple() == pytest.approx((0.2, 0.25, 0.2, 0.3))
    assert box_b.outline[0][1] == pytest.approx((60.0, 10.0))


def test_reads_cvat_and_label_studio_coco(tmp_path: Path) -> None:
    (tmp_path / "images").mkdir()
    cv2.imwrite(str(tmp_path / "images" / "a.png"), np.zeros((50, 100, 3), np.uint8))
    cvat = {
        "licenses": [], "info": {},
        "categories": [{"id": 1, "name": "person", "supercategory": ""}],
        "images": [{"id": 7, "file_name": "a.png", "width": 100, "height": 50}],
        "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "bbox": [10, 5, 20, 10], "area": 200,
                         "segmentation": [], "iscrowd": 0, "attributes": {"occluded": False, "track_id": 4}},
                        {"id": 2, "image_id": 7, "category_id": 1, "bbox": [0, 0, 100, 50], "iscrowd": 1,
                         "segmentation": {"counts": [0, 5000], "size": [50, 100]}}],
    }
    (tmp_path / "annotations").mkdir()
    (tmp_path / "annotations" / "instances_default.json").write_text(json.dumps(cvat))
    ds = read_coco(tmp_path / "annotations" / "instances_default.json")
    (rec,) = ds.images
    assert rec.file_name == "images/a.png" and ds.root == str(tmp_path)
    (obj,) = rec.objects  # the crowd region is skipped
    assert obj.box.as_tuple() == pytest.approx((0.2, 0.2, 0.2, 0.2))
    assert obj.track_id == 4
    studio = {
        "images": [{"id": 0, "file_name": "images\\a.png"}],  # no size: read from the image
        "categories": [{"id": 0, "name": "person"}],
        "annotations": [{"id": 0, "image_id": 0, "category_id": 0, "bbox": [50, 25, 50, 25], "ignore": 0, "iscrowd": 0}],
    }
    (tmp_path / "result.json").write_text(json.dumps(studio))
    ds2 = read_coco(tmp_path / "result.json")
    (rec2,) = ds2.images
    assert rec2.file_name == "images/a.png" and (rec2.width, rec2.height) == (100, 50)
    assert rec2.objects[0].box.as_tuple() == pytest.approx((0.75, 0.75, 0.5, 0.5))
    assert rec2.objects[0].category == 0


@pytest.mark.parametrize(
    "text, message, line",
    [
        ("0 0.5 0.5 0.1\n", "expected 'class cx cy w h'", 1),
        ("0 0.5 0.5 0.1 0.1\n0 0.5 abc 0.1 0.1\n", "not a number", 2),
        ("1.5 0.5 0.5 0.1 0.1\n", "non-negative integer", 1),
        ("0 0.5 0.5 -0.1 0.1\n", "must be positive", 1),
        ("0 320 240 50 80\n", "not normalised", 1),
        ("3 0.5 0.5 0.1 0.1\n", "only 1 class", 1),
        ("0 nan 0.5 0.1 0.1\n", "non-finite", 1),
    ],
)
def test_corrupt_yolo_lines_name_the_file_and_line(text: str, message: str, line: int) -> None:
    with pytest.raises(LabelFormatError, match=message) as info:
        parse_label_text(text, "labels/train/x.txt", n_classes=1)
    assert info.value.path == "labels/train/x.txt" and info.value.line == line
    assert str(info.value).startswith(f"labels/train/x.txt:{line}: ")


def test_corrupt_files_on_disk_give_errors_with_the_path(tmp_path: Path) -> None:
    (tmp_path / "images" / "train").mkdir(parents=True)
    (tmp_path / "labels" / "train").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "images" / "train" / "a.png"), np.zeros((8, 8, 3), np.uint8))
    bad = tmp_path / "labels" / "train" / "a.txt"
    bad.write_bytes(b"\xff\xfe\x00garbage\x00\xff")
    with pytest.raises(LabelFormatError, match="a.txt"):
        read_yolo(tmp_path)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(LabelFormatError, match="bad.json: not valid JSON"):
        read_coco(tmp_path / "bad.json")
    (tmp_path / "orphan.json").write_text(json.dumps({
        "images": [{"id": 1, "file_name": "x.png", "width": 8, "height": 8}],
        "categories": [{"id": 1, "name": "person"}],
        "annotations": [{"id": 1, "image_id": 2, "category_id": 1, "bbox": [0, 0, 1, 1]}],
    }))
    with pytest.raises(LabelFormatError, match="orphan.json: annotation refers to image id 2"):
        read_coco(tmp_path / "orphan.json")
    (tmp_path / "nosize.json").write_text(json.dumps({
        "images": [{"id": 1, "file_name": "missing.png"}],
        "categories": [{"id": 1, "name": "person"}],
        "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "bbox": [0, 0, 1, 1]}],
    }))
    with pytest.raises(LabelFormatError, match="no width/height"):
        read_coco(tmp_path / "nosize.json")
    (tmp_path / "data.yaml").write_text("train: nowhere/\nnames: [person]\n")
    with pytest.raises(LabelFormatError, match="data.yaml: split 'train' points at"):
        read_yolo(tmp_path / "data.yaml")
    with pytest.raises(FileNotFoundError, match="no such"):
        read_yolo(tmp_path / "absent")


def test_image_size_reads_headers(tmp_path: Path) -> None:
    for ext in (".png", ".jpg", ".bmp"):
        path = tmp_path / f"x{ext}"
        cv2.imwrite(str(path), np.zeros((37, 53, 3), np.uint8))
        assert image_size(path) == (53, 37)
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0\x00")
    with pytest.raises(ValueError, match="broken.jpg"):
        image_size(tmp_path / "broken.jpg")


def test_reads_an_ultralytics_export_with_an_image_list_and_named_classes(tmp_path: Path) -> None:
    (tmp_path / "images" / "train").mkdir(parents=True)
    (tmp_path / "labels" / "train").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "images" / "train" / "f1.jpg"), np.zeros((30, 40, 3), np.uint8))
    (tmp_path / "labels" / "train" / "f1.txt").write_text("1 0.5 0.5 0.5 0.5\n")
    (tmp_path / "train.txt").write_text("images/train/f1.jpg\n")
    (tmp_path / "data.yaml").write_text("path: .\ntrain: train.txt\nnames:\n  0: car\n  1: person\n")
    ds = read_yolo(tmp_path)
    assert ds.names == ("car", "person")
    (rec,) = ds.images
    assert (rec.file_name, rec.split, rec.width) == ("images/train/f1.jpg", "train", 40)
    assert rec.objects[0].category == 1


def test_keep_classes_renumbers_and_drops_the_rest() -> None:
    from ground.datasets.records import keep_classes

    objs = (ObjectLabel(Box(0.5, 0.5, 0.1, 0.1), category=0), ObjectLabel(Box(0.2, 0.2, 0.1, 0.1), category=1))
    ds = Dataset(("bag", "Person"), (ImageRecord("a.jpg", 10, 10, objs),))
    kept = keep_classes(ds)
    assert kept.names == ("person",)
    assert [(o.category, o.box.cx) for o in kept.images[0].objects] == [(0, 0.2)]
    with pytest.raises(ValueError, match="none of the classes"):
        keep_classes(ds, ("car",))
