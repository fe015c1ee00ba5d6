"""``panodock view``: the operator page for every pad on an MQTT broker, or for a recorded flight.

    panodock view --mqtt mqtt://fleet:1883 [--web 127.0.0.1:8090]      # one card per pad; click to open
    panodock view --log air_events.jsonl [--recording DIR] [--speed 4] [--loop]

The fleet page reads the topics the ground unit publishes (``panodock/<pad>/status``, ``persons``,
``landing_state``); the replay plays the air unit's event log (states, reasons, vehicle, spot) and,
with ``--recording``, the recorded frames as the picture. Both are read-only (the parameters of a
pad are changed on the pad's own page, ``panodock ground --web``). Stops on Ctrl-C / SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="the operator page for a fleet (MQTT) or a recorded flight (event log)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--mqtt", default=None, metavar="URL", help="MQTT broker the pads publish on, mqtt://HOST[:PORT]")
    what.add_argument("--log", type=Path, default=None, metavar="FILE", help="the air unit's event log (JSON lines)")
    p.add_argument("--recording", type=Path, default=None, metavar="DIR",
                   help="with --log: a recording folder whose frames are the picture")
    p.add_argument("--speed", type=float, default=1.0, help="with --log: times real time (default 1)")
    p.add_argument("--loop", action="store_true", help="with --log: start again at the end")
    p.add_argument("--web", default="127.0.0.1:8090", metavar="HOST:PORT", help="where to serve the page")
    p.add_argument("--web-remote", action="store_true", help="allow a non-loopback --web address")
    p.add_argument("--air-params", type=Path, default=None, metavar="FILE",
                   help="the air unit's parameter file, for the zones drawn (default: the air defaults)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ground.web.access import new_token, parse_web_address
    from ground.web.feed import PadFeed
    from ground.web.server import WebServer
    from panodock.harness.cli.ground_unit_cmd import air_zones

    try:
        address = parse_web_address(args.web, allow_remote=args.web_remote)
    except ValueError as exc:
        print(f"panodock view: error: {exc}", file=sys.stderr)
        return 2
    zones = air_zones(args.air_params)
    feeds: dict[str, PadFeed] = {}
    source = None
    try:
        if args.mqtt is not None:
            from ground.web.fleet import FleetListener

            source = FleetListener(args.mqtt, feeds, zones=zones)
            title = f"fleet on {source.host}:{source.port}"
        else:
            from panodock.harness.view.replay import ReplayPlayer, load_flight

            flight = load_flight(args.log)
            player = ReplayPlayer(flight, recording=args.recording, speed=args.speed, loop=args.loop)
            feed = PadFeed("replay", title=f"replay of {args.log.name}", zones=zones, clock=player.clock)
            feeds[feed.key] = feed
            source = player
            title = f"replay of {args.log.name}"
        server = WebServer(feeds, address, token=new_token(), fleet=args.mqtt is not None, title=title).start()
    except (ValueError, OSError) as exc:
        print(f"panodock view: error: {exc}", file=sys.stderr)
        return 2
    if args.mqtt is not None:
        source.start()
    else:
        source.start(feeds["replay"])
    print(f"panodock view: {title} on {server.url}", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        stop.wait(args.duration)
    finally:
        source.stop()
        server.stop()
    return 0
