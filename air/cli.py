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
    p.add_argument("--json", action="store_true", help="print state changes and status as JSON lines")
    p.add_argument("--quiet", action="store_true", help="print only errors and the final outcome")
    p.add_argument("--status-period", type=float, default=5.0, metavar="S",
                   help="seconds between status lines (rate, persons, link, feed age, battery)")
    p.add_argument("--setpoint-times", type=Path, default=None,
                   help="diagnostics: write the monotonic send time of every setpoint to this file at exit")


from panodock.console import Ticker
from panodock.eventlog import JsonLinesLog


def run(args: argparse.Namespace) -> int:
    from air.companion import Companion
    from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
    from air.waypoints import WaypointError, load_waypoints
    from panodock.link import LinkError, MavLink
    from panodock.params import ParamStore
    from panodock.signing import KeyFileError, SigningConfig, load_key

    from panodock.console import Console

    console = Console("air", as_json=args.json, quiet=args.quiet)
    store, report = ParamStore.open(AIR_PARAMS, args.params or DEFAULT_PARAMS.expanduser())
    if report.unreadable:
        print(f"panodock air: error: {report.problems[0]}", file=sys.stderr)
        return 2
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
    companion = Companion(fcu=fcu, pad=pad, store=store, event_log=_ConsoleLog(args.log, console),
                          waypoints=waypoints, realtime_priority=args.rt_priority)
    console.line("change", f"started: PX4 on {args.fcu}, pad on {args.pad}"
                 f"{' (signed)' if signing else ' (UNSIGNED)'}, parameters {store.path}")

    def on_signal(signum, _frame) -> None:
        companion.request_stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    companion.streamer.record_times = args.setpoint_times is not None
    companion.start_links()
    waiting = Ticker(lambda: _waiting_line(console, companion, args.fcu), 1.0).start()
    status = Ticker(lambda: _status_line(console, companion), max(0.5, args.status_period)).start()
    try:
        result = companion.run()
    finally:
        waiting.stop()
        status.stop()
        companion.shutdown()
        if args.setpoint_times is not None:
            args.setpoint_times.write_text("".join(f"{t:.6f}\n" for t in companion.streamer.sent_times))
        fcu.close()
        pad.close()
    if result.problems:
        print("panodock air: refusing to fly: " + "; ".join(result.problems), file=sys.stderr)
        return 3
    console.line("summary", json.dumps({"outcome": result.outcome, "state": result.state}),
                 outcome=result.outcome, state=result.state)
    return 0


def _waiting_line(console, companion, fcu_url: str) -> None:
    """While PX4 has not been heard: a line a second saying what is awaited."""
    if companion.shell is not None or companion.vehicle.connected():
        return
    console.line("wait", f"waiting for a PX4 heartbeat on {fcu_url}")


def _status_line(console, companion) -> None:
    if companion.shell is None:
        return
    snap = companion.vehicle.snapshot()
    feed = companion.feed.snapshot()
    battery = "?" if snap.battery_remaining is None else f"{snap.battery_remaining * 100:.0f}%"
    age = "none" if feed.age_s is None else f"{feed.age_s:.2f}s"
    feed_text = f"{len(feed.persons)} persons" if feed.known else f"feed unknown ({feed.reason})"
    console.line("status", f"{companion.mission.state.value} | {feed_text} | feed age {age} | "
                 f"feed {companion.feed.frames_received} frames | setpoints {companion.streamer.rate_text()} | "
                 f"PX4 {'link ok' if snap.connected else 'LINK LOST'} | battery {battery}",
                 state=companion.mission.state.value, persons=len(feed.persons), feed_known=feed.known,
                 feed_age_s=feed.age_s, px4_connected=snap.connected, battery=snap.battery_remaining)


class _ConsoleLog(JsonLinesLog):
    """The event log, also telling the operator of each state change, command and refusal."""

    def __init__(self, path, console) -> None:
        super().__init__(path)
        self.console = console

    def write(self, record) -> None:
        super().write(record)
        event = record.get("event")
        if event == "transition":
            src, dst = record.get("from"), record.get("to")
            cause = ": ".join(str(x) for x in (record.get("cause"), record.get("reason")) if x)
            self.console.line("change", f"{src} -> {dst}" + (f": {cause}" if cause else ""), record=record)
        elif event in ("command", "command_result", "refused", "start", "shutdown", "param_refused"):
            detail = {k: v for k, v in record.items() if k not in ("t", "event")}
            self.console.line("change" if event != "refused" else "warning",
                              f"{event} " + " ".join(f"{k}={v}" for k, v in detail.items()), record=record)


def main(argv: list[str] | None = None) -> int:
    from panodock.errors import OneLineParser, run_guarded, version

    parser = OneLineParser(prog="panodock-air", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"panodock-air {version()}")
    add_arguments(parser)
    return run_guarded("panodock-air", run, parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
