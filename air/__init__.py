"""The air unit: a PX4 offboard companion that lands safely around the people the pad sees.

Imports pymavlink, numpy and scipy only (no torch, no OpenCV).
"""
