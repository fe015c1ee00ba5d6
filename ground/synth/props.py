"""Distractors that are not people: poles, round tables, stools and bins around the pad.

A prop is a static set of capsules/cylinders with one colour; it occludes people like anything else
but is never labelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ground.synth.people import PART_NAMES, BodyParts

PROP_KINDS = ("pole", "table", "stool", "bin")
_SEAT = PART_NAMES.index("seat")


@dataclass(frozen=True)
class Prop:
    """A static distractor: its parts (pad frame) and colour (BGR, 0..1)."""

    kind: str
    north: float
    east: float
    parts: BodyParts
    colour: tuple[float, float, float]


def random_prop(rng: np.random.Generator, north: float, east: float, ground_down: float) -> Prop:
    """A distractor of a random kind standing on the ground at ``(north, east)``."""
    kind = str(rng.choice(PROP_KINDS))
    g = ground_down
    rows: list[tuple[tuple[float, float, float], tuple[float, float, float], float, float, bool]] = []
    if kind == "pole":
        height = rng.uniform(1.5, 3.0)
        radius = rng.uniform(0.03, 0.08)
        rows.append(((north, east, g), (north, east, g - height), radius, radius, True))
    elif kind == "table":
        top = rng.uniform(0.7, 0.8)
        radius = rng.uniform(0.35, 0.6)
        rows.append(((north, east, g - top + 0.03), (north, east, g - top), radius, radius, True))
        rows.append(((north, east, g), (north, east, g - top + 0.03), 0.05, 0.05, False))
    elif kind == "stool":
        top = rng.uniform(0.4, 0.65)
        radius = rng.uniform(0.15, 0.22)
        rows.append(((north, east, g - top + 0.04), (north, east, g - top), radius, radius, True))
        for k in range(3):
            a = 2 * math.pi * k / 3
            foot = (north + 0.8 * radius * math.cos(a), east + 0.8 * radius * math.sin(a), g)
            rows.append((foot, (north, east, g - top + 0.04), 0.02, 0.02, False))
    else:  # a bin or a bollard
        height = rng.uniform(0.5, 1.0)
        radius = rng.uniform(0.15, 0.3)
        rows.append(((north, east, g), (north, east, g - height), radius, radius * 0.9, True))
    colour = tuple(float(v) for v in rng.uniform(0.15, 0.8, size=3))
    n = len(rows)
    parts = BodyParts(
        a=np.array([r[0] for r in rows], dtype=float),
        b=np.array([r[1] for r in rows], dtype=float),
        ra=np.array([r[2] for r in rows], dtype=float),
        rb=np.array([r[3] for r in rows], dtype=float),
        material=np.zeros(n, dtype=np.int64),
        part=np.full(n, _SEAT, dtype=np.int64),
        person=np.zeros(n, dtype=bool),
        flat=np.array([r[4] for r in rows], dtype=bool),
    )
    return Prop(kind, float(north), float(east), parts, (colour[0], colour[1], colour[2]))
