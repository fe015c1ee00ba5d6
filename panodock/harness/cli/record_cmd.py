"""``panodock record`` and ``panodock join-truth``: real recordings of a pad and their ground truth.

    panodock record --source /dev/video0 --out rec01 --max-seconds 120      # frames + timestamps
    panodock join-truth --recording rec01 --labels rec01/labels.json --truth uwb.csv --out rec01
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from panodock.errors import CliError


def register(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("record", help="save timestamped frames from a camera or video",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--source", required=True, help="camera index, device path (/dev/video0), video file or RTSP URL")
    r.add_argument("--out", type=Path, required=True, help="recording folder to create")
    r.add_argument("--id", default=None, help="recording id (default: the folder name)")
    r.add_argument("--max-frames", type=int, default=None)
    r.add_argument("--max-seconds", type=float, default=None)
    r.add_argument("--every", type=int, default=1, help="keep one frame in this many")
    r.set_defaults(func=run_record)
    j = sub.add_parser("join-truth", help="pair a recording's boxes with a ground-truth CSV (t,id,x,y)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    j.add_argument("--recording", type=Path, required=True, help="recording folder (from panodock record)")
    j.add_argument("--labels", type=Path, required=True, help="boxes: YOLO folder / data YAML or COCO JSON")
    j.add_argument("--truth", type=Path, required=True, help="ground truth CSV: t, id, x (north), y (east)")
    j.add_argument("--out", type=Path, required=True, help="folder for distances.csv and trajectory.csv")
    j.add_argument("--camera-north", type=float, default=0.0, help="camera position in the truth frame")
    j.add_argument("--camera-east", type=float, default=0.0)
    j.add_argument("--time-offset", type=float, default=0.0, help="truth time = frame time + offset (s)")
    j.set_defaults(func=run_join)


def run_record(args: argparse.Namespace) -> int:
    from ground.recording import record

    try:
        summary = record(args.source, args.out, recording_id=args.id, max_frames=args.max_frames,
                         max_seconds=args.max_seconds, every=args.every)
    except (ValueError, OSError) as exc:
        raise CliError(str(exc)) from None
    print(json.dumps(summary.__dict__))
    return 0


def run_join(args: argparse.Namespace) -> int:
    from ground.datasets.gt_join import JoinSettings, join_files
    from ground.datasets.records import LabelFormatError

    args.out.mkdir(parents=True, exist_ok=True)
    settings = JoinSettings(camera_north=args.camera_north, camera_east=args.camera_east,
                            time_offset=args.time_offset)
    try:
        result = join_files(args.recording, args.labels, args.truth, distance_table=args.out / "distances.csv",
                            trajectory_csv=args.out / "trajectory.csv", settings=settings)
    except (LabelFormatError, ValueError, OSError) as exc:
        raise CliError(str(exc)) from None
    print(json.dumps({"rows": len(result.rows), "trajectory_points": len(result.trajectory),
                      "unmatched_boxes": result.unmatched_boxes, "unmatched_tracks": result.unmatched_tracks,
                      "distance_table": str(args.out / "distances.csv")}))
    return 0
