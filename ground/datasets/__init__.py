"""Data sets of the ground unit: YOLO and COCO labels, trajectories, distance tables, recordings."""
