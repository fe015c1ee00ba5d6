"""``panodock sim vehicle``: a simulated PX4 multicopter on a MAVLink 2 UDP link until Ctrl-C.

``--url udpout:127.0.0.1:14540`` sends to a companion listening there (as PX4 SITL does);
``--url udpin:0.0.0.0:14540`` listens and replies to whoever last sent to it. ``--gcs-url
udpout:127.0.0.1:14550 --gcs-local-port 18570`` adds PX4 SITL's GCS link. No RC is connected
unless ``--rc``.
"""

from __future__ import annotations

import argparse
import time


class _ScaledClock:
    """Wall time running ``factor`` times faster (PX4_SIM_SPEED_FACTOR-like)."""

    def __init__(self, factor: float) -> None:
        self._factor = factor
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self._factor

    def sleep_until(self, t: float) -> None:
        remaining = (t - self.now()) / self._factor
        if remaining > 0:
            time.sleep(remaining)

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt / self._factor)

    def register(self) -> None:
        return None

    def unregister(self) -> None:
        return None


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return name.strip().upper(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (e.g. COM_OF_LOSS_T=2.0), got {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", default="udpout:127.0.0.1:14540", help="udpin:HOST:PORT or udpout:HOST:PORT")
    parser.add_argument("--gcs-url", default=None,
                        help="a GCS link too, e.g. udpout:127.0.0.1:14550 (replies to the last sender)")
    parser.add_argument("--gcs-local-port", type=int, default=None, help="the GCS link's own port (PX4: 18570)")
    parser.add_argument("--rc", action="store_true", help="an RC (safety pilot) is connected (default: none)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the estimate noise")
    parser.add_argument("--noise", action="store_true", help="position estimate drift and noise as in SIH")
    parser.add_argument("--speedup", type=float, default=1.0, help="simulated seconds per wall second")
    parser.add_argument("--prearm-delay", type=float, default=4.0, help="seconds after boot before arming")
    parser.add_argument(
        "--param", type=_param, action="append", default=[], metavar="NAME=VALUE", help="PX4 parameter (repeatable)"
    )
    parser.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")


def run(args: argparse.Namespace) -> int:
    from panodock.errors import CliError
    from panodock.clock import RealClock
    from panodock.harness.px4.model import Px4Model
    from panodock.harness.px4.vehicle import SimulatedPx4

    if not args.speedup > 0:
        raise CliError(f"--speedup must be > 0, got {args.speedup}")
    clock = RealClock() if args.speedup == 1.0 else _ScaledClock(args.speedup)
    try:
        model = Px4Model(
            dict(args.param), seed=args.seed, noise=args.noise, boot_time=clock.now(), prearm_delay=args.prearm_delay,
            rc_present=args.rc,
        )
        vehicle = SimulatedPx4(args.url, gcs_url=args.gcs_url, gcs_local_port=args.gcs_local_port, clock=clock,
                               model=model)
    except (ValueError, OSError) as exc:
        raise CliError(str(exc)) from None
    vehicle.start()
    print(f"simulated PX4 (sysid 1, compid 1, MAVLink 2) {vehicle.address}", flush=True)
    end = None if args.duration is None else time.monotonic() + args.duration
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.stop()
    return 0
