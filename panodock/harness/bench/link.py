"""``panodock bench link``: signed bytes per processed frame and per second at 30 Hz, by persons count."""

from __future__ import annotations

import argparse

from panodock.persons_codec import frame_sizes

SIK_57600_BYTES_PER_S = 5760  # 57,600 baud 8N1
RATE_HZ = 30
COUNTS = (0, 5, 10, 20)


def run(args: argparse.Namespace | None = None) -> dict:
    signed = frame_sizes(COUNTS, signed=True)
    unsigned = frame_sizes(COUNTS, signed=False)
    per_s = {str(n): signed[n] * RATE_HZ for n in COUNTS}
    return {
        "budget_bytes_per_s": SIK_57600_BYTES_PER_S,
        "rate_hz": RATE_HZ,
        "bytes_per_frame_signed": {str(n): signed[n] for n in COUNTS},
        "bytes_per_frame_unsigned": {str(n): unsigned[n] for n in COUNTS},
        "bytes_per_s_30hz": per_s,
        "budget_fraction_30hz": {k: round(v / SIK_57600_BYTES_PER_S, 4) for k, v in per_s.items()},
        "messages_per_frame": {str(n): max(1, -(-n // 10)) for n in COUNTS},
    }
