"""``panodock air`` / ``panodock-air``: run the air unit from its parameters.

    panodock air --fcu udpin:0.0.0.0:14540 --pad udpin:0.0.0.0:14600 --key pad.key

Exits cleanly on SIGINT/SIGTERM after commanding a safe state (Hold when it is flying the vehicle).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

DEFAULT_PARAMS = Path("~/.config/panodock/air_params.json")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fcu", default="udpin:0.0.0.0:14540",
                   help="MAVLink URL of PX4 (udpin:HOST:PORT, udpout:, tcp:, /dev/ttyX:BAUD)")
    p.add_argument("--pad", default="udpin:0.0.0.0:14600", help="MAVLink URL of the pad link")
    p.add_argument("--key", type=Path, default=None, help="32-byte signing key file of the pad link")
    p.add_argument("--params", type=Path, default=None, help=f"parameter file (default {DEFAULT_PARAMS})")
    p.add_argument("--waypoints", type=Path, default=None,
                   help="mission waypoints: CSV of north,east,down offsets from the pad, or a QGC .plan")
    p.add_argument("--log", type=Path, default=Path("air_events.jsonl"), help="event log (JSON lines)")
    p.add_argument("--sysid", type=int, default=None, help="MAVLink system id of the companion (default PDA_SYSID)")
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="run the setpoint thread SCHED_FIFO at priority N (1-99; needs CAP_SYS_NICE or "
                        "LimitRTPRIO in the systemd unit; refused: logged, and it runs as before). 0 = off")
    p.add_argument("--setpoint-times", type=Path, default=None,
                   help="diagnostics: write the monotonic send time of every setpoint to this file at exit")


def run(args: argparse.Namespace) -> int:
    from air.companion import Companion
    from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
    from air.waypoints import WaypointError, load_waypoints
    from panodock.eventlog import JsonLinesLog
    from panodock.link import LinkError, MavLink
    from panodock.params import ParamStore
    from panodock.signing import KeyFileError, SigningConfig, load_key

    store, report = ParamStore.open(AIR_PARAMS, args.params or DEFAULT_PARAMS.expanduser())
    for problem in report.problems:
        print(f"warning: {problem}", file=sys.stderr)
    values = store.snapshot()
    try:
        waypoints = load_waypoints(args.waypoints) if args.waypoints else ()
        signing = None
        if values["PDA_PAD_SIGNED"]:
            if args.key is None:
                print("panodock air: error: PDA_PAD_SIGNED = 1 needs --key FILE (or set it to 0 for testing)",
                      file=sys.stderr)
                return 2
            signing = SigningConfig(load_key(args.key))
        if not 0 <= args.rt_priority <= 99:
            print(f"panodock air: error: --rt-priority must be 0 (off) to 99, got {args.rt_priority}",
                  file=sys.stderr)
            return 2
        sysid = args.sysid or int(values["PDA_SYSID"])
        fcu = MavLink(args.fcu, source_system=sysid, source_component=AIR_COMPONENT_ID)
        pad = MavLink(args.pad, source_system=sysid, source_component=AIR_COMPONENT_ID, signing=signing)
    except (WaypointError, KeyFileError, LinkError) as exc:
        print(f"panodock air: error: {exc}", file=sys.stderr)
        return 2
    companion = Companion(fcu=fcu, pad=pad, store=store, event_log=JsonLinesLog(args.log),
                          waypoints=waypoints, realtime_priority=args.rt_priority)

    def on_signal(signum, _frame) -> None:
        companion.request_stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    companion.streamer.record_times = args.setpoint_times is not None
    companion.start_links()
    try:
        result = companion.run()
    finally:
        companion.shutdown()
        if args.setpoint_times is not None:
            args.setpoint_times.write_text("".join(f"{t:.6f}\n" for t in companion.streamer.sent_times))
        fcu.close()
        pad.close()
    if result.problems:
        print("panodock air: refusing to fly:\n  " + "\n  ".join(result.problems), file=sys.stderr)
        return 3
    print(json.dumps({"outcome": result.outcome, "state": result.state}))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="panodock-air", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
