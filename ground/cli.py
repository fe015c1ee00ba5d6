"""``panodock ground`` / ``panodock-ground``: run the pad's perception pipeline and broadcast it.

    panodock ground --source /dev/video0 --weights yolov7-tiny.onnx --link /dev/ttyUSB0:57600 --key pad.key
    panodock ground --source synthetic:3 --link udpout:127.0.0.1:14600 --key pad.key   # oracle detector
    panodock ground --source rtsp://cam/stream --weights best.pt --backend tensorrt --mqtt mqtt://fleet:1883

Sources: ``/dev/videoN`` or ``N`` (V4L2), a video file, ``rtsp://``/``http://`` streams, a folder of
images (or a recording folder), ``synthetic[:SEED]`` (the renderer; without ``--weights`` its labels
are the detections, flagged SIMULATED in the status). Every processed frame goes out as
PANODOCK_PERSONS (an empty frame too), PANODOCK_PAD_STATUS at 1 Hz and whenever the health changes;
the ground parameters (PDG_*) are served over MAVLink on the same link (and on ``--gcs`` if given).
Without a detector or distance model the pad still runs and says so: its status is unhealthy.

MQTT topics (``--mqtt``): ``panodock/<pad>/status`` (retained, last will "offline"),
``panodock/<pad>/persons``, ``panodock/<pad>/landing_state``. Stops on SIGINT/SIGTERM.

``--web 127.0.0.1:8080`` (or ``--web 8080``) serves the operator page (:mod:`ground.web`): the
camera picture with boxes, the top view, the timeline and the parameters; read-only without the
token it prints at start, which any change needs. A non-loopback host needs ``--web-remote``.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

DEFAULT_PARAMS = Path("~/.config/panodock/ground_params.json")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--source", default="synthetic", help="camera: /dev/videoN, N, file, rtsp://..., folder, synthetic[:SEED]")
    p.add_argument("--link", default="udpout:127.0.0.1:14600",
                   help="MAVLink URL of the pad link (udpout:, udpin:, tcp:, /dev/ttyX:BAUD; 'none' = no link)")
    p.add_argument("--key", type=Path, default=None, help="32-byte signing key file of the pad link")
    p.add_argument("--gcs", default=None,
                   help="MAVLink URL for a ground station (e.g. udpin:0.0.0.0:14650): the pad's PDG_* parameters, "
                        "served as compid 100 of the vehicle's system PDG_VEH_SYSID")
    p.add_argument("--params", type=Path, default=None, help=f"parameter file (default {DEFAULT_PARAMS})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter for this run (not saved), e.g. --set PDG_PUB_RATE=20")
    p.add_argument("--detector", choices=("auto", "yolo", "oracle", "none"), default="auto",
                   help="auto: yolo with --weights, the oracle on the synthetic source, else none")
    p.add_argument("--weights", type=Path, default=None, help="detector weights (.pt/.safetensors/.npz) or .onnx")
    p.add_argument("--backend", choices=("torch", "onnx", "tensorrt"), default="onnx", help="inference backend")
    p.add_argument("--device", default="cpu", help="torch device (cpu, cuda)")
    p.add_argument("--threads", type=int, default=None, help="inference threads")
    p.add_argument("--distance-model", type=Path, default=None, help="distance model .json (default: the shipped one)")
    p.add_argument("--calibration", type=Path, default=None, help="fisheye calibration JSON")
    p.add_argument("--mqtt", default=None, help="MQTT broker, mqtt://HOST[:PORT]")
    p.add_argument("--video", type=Path, default=None, help="write an annotated video here (.mp4 or .avi)")
    p.add_argument("--trajectory", type=Path, default=None, help="write the tracked persons as t,id,x,y CSV here")
    p.add_argument("--fps", type=float, default=None, help="frame rate of folder and synthetic sources")
    p.add_argument("--size", default=None, help="frame size WxH to ask the camera (or render) for")
    p.add_argument("--no-realtime", action="store_true", help="read files/folders as fast as possible")
    p.add_argument("--oracle-miss-rate", type=float, default=0.0, help="oracle: chance to miss a person per frame")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many processed frames")
    p.add_argument("--seed", type=int, default=0, help="random seed of the oracle detector")
    p.add_argument("--allow-degraded", action="store_true",
                   help="run even with a start-up problem (no detector weights, no distance model, broker "
                        "unreachable): the status says so; without it such a problem stops the start")
    p.add_argument("--web", default=None, metavar="HOST:PORT",
                   help="serve the operator page here (PORT alone: 127.0.0.1; off by default)")
    p.add_argument("--web-remote", action="store_true",
                   help="allow --web on a non-loopback address (whoever reaches it sees the people around the pad)")
    p.add_argument("--json", action="store_true", help="print health changes and status as JSON lines")
    p.add_argument("--quiet", action="store_true", help="print only errors and the final summary")
    p.add_argument("--status-period", type=float, default=5.0, metavar="S", help="seconds between status lines")


def _size(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        w, _, h = text.lower().partition("x")
        return int(w), int(h or w)
    except ValueError:
        raise ValueError(f"--size must be WxH, got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    from ground.parameters import GROUND_COMPONENT_ID, GROUND_PARAMS
    from ground.pipeline.build import BuildError, GroundConfig, build_pipeline
    from panodock.dialect import mavlink
    from panodock.link import LinkError, MavLink
    from panodock.params import ParamError, ParamStore
    from panodock.params.server import ParamServer
    from panodock.signing import KeyFileError, load_key

    from panodock.console import Console, Ticker

    console = Console("ground", as_json=args.json, quiet=args.quiet)
    store, report = ParamStore.open(GROUND_PARAMS, args.params or DEFAULT_PARAMS.expanduser())
    if report.unreadable:
        print(f"panodock ground: error: {report.problems[0]}", file=sys.stderr)
        return 2
    for problem in report.problems:
        print(f"warning: {problem}", file=sys.stderr)
    gcs = None
    try:
        for item in args.set:
            name, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--set wants NAME=VALUE, got {item!r}")
            store.set(name.strip().upper(), value, persist=False)
        if args.weights is not None and not args.weights.is_file():
            raise ValueError(f"--weights {args.weights}: no such file")
        for url in (args.link, args.gcs):
            if url and url != "none":
                check_url(url)
        if args.mqtt and not args.allow_degraded:
            _check_broker(args.mqtt)
        web_address = None
        if args.web is not None:
            from ground.web.access import parse_web_address

            web_address = parse_web_address(args.web, allow_remote=args.web_remote)
        key = load_key(args.key) if args.key is not None else None
        config = GroundConfig(
            source=args.source, link_url=None if args.link == "none" else args.link, key=key,
            detector=args.detector, weights=args.weights, backend=args.backend, device=args.device,
            threads=args.threads, distance_model=args.distance_model, calibration=args.calibration,
            mqtt_url=args.mqtt, video=args.video, trajectory=args.trajectory, realtime=not args.no_realtime,
            fps=args.fps, size=_size(args.size), oracle_miss_rate=args.oracle_miss_rate, seed=args.seed)
        pipeline = build_pipeline(config, store)
        if args.gcs:
            # as a component of the vehicle's system (PDG_VEH_SYSID), so that QGC lists the pad's
            # parameters with the vehicle's (QGC groups components by system id)
            gcs = ParamServer(MavLink(args.gcs, source_system=int(store.get("PDG_VEH_SYSID")),
                                      source_component=GROUND_COMPONENT_ID), store, mav_type=mavlink.MAV_TYPE_CAMERA,
                              ).start()
    except (ParamError, KeyFileError, BuildError, LinkError, ValueError) as exc:
        print(f"panodock ground: error: {exc}", file=sys.stderr)
        return 2
    problems = list(pipeline.parts.problems)
    if problems and not args.allow_degraded:
        if gcs is not None:
            gcs.stop()
        if pipeline.parts.link is not None:
            pipeline.parts.link.close()
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        print(f"panodock ground: error: {problems[0]}{more}; fix it, or run with --allow-degraded", file=sys.stderr)
        return 2
    for problem in problems:
        console.line("warning", f"DEGRADED: {problem}")
    web = None
    if web_address is not None:
        web = _start_web(pipeline, web_address, args, console)
        if web is None:
            _stop_services(pipeline, gcs, None)
            return 2
    seen = {"persons": 0, "health": None}
    pipeline.on_frame.append(lambda frame: seen.__setitem__("persons", len(frame.persons)))

    def on_status(health) -> None:
        name = _HEALTH.get(health.health, str(health.health))
        if name != seen["health"]:
            console.line("change", f"health {seen['health'] or 'START'} -> {name}", health=name, faults=health.faults)
            seen["health"] = name

    def status_line() -> None:
        st, b = pipeline.stats, pipeline.parts.broadcaster
        link = "no link" if pipeline.parts.link is None else f"{args.link} sent {b.frames_sent if b else 0}"
        if pipeline.parts.link is not None and args.link.startswith("udpin:") and not pipeline.parts.link.stats.received:
            link += " (no peer heard yet: nothing delivered)"
        frame_age = "none" if pipeline._last_frame_at is None else f"{pipeline.clock.now() - pipeline._last_frame_at:.2f}s"
        console.line("status", f"{seen['health'] or 'START'} | {pipeline._rate.rate(pipeline.clock.now()):.1f} Hz | "
                     f"{seen['persons']} persons | camera frame age {frame_age} | link {link} | "
                     f"processed {st.processed}" + (" | DEGRADED" if problems else ""),
                     processed=st.processed, persons=seen["persons"], degraded=bool(problems))

    pipeline.on_status.append(on_status)
    console.line("change", f"started: camera {args.source}, link {args.link}, parameters {store.path}")
    ticker = Ticker(status_line, max(0.5, args.status_period)).start()
    stop = {"now": False}

    def on_signal(_signum: int, _frame: object) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    _HEALTH.update(_health_names())
    try:
        stats = pipeline.run(duration_s=args.duration, max_frames=args.max_frames, stop_requested=lambda: stop["now"])
    finally:
        ticker.stop()
        _stop_services(pipeline, gcs, web)
    summary = stats.as_dict()
    b = pipeline.parts.broadcaster
    if b is not None:
        delivered_to_peer = not (args.link.startswith("udpin:") and pipeline.parts.link.stats.received == 0)
        summary.update(frames_sent=b.frames_sent if delivered_to_peer else 0, frames_skipped=b.frames_skipped)
    console.line("summary", json.dumps(summary), **summary)
    return 0


_HEALTH = {}


def _stop_services(pipeline, gcs, web) -> None:
    """Stop what runs beside the pipeline: the web page, the GCS parameter server, MQTT, the link."""
    for service in (web, gcs, pipeline.parts.mqtt):
        if service is not None:
            service.stop()
    if pipeline.parts.link is not None:
        pipeline.parts.link.close()


def _start_web(pipeline, address, args: argparse.Namespace, console):
    """The operator page on ``address`` (None, said on stderr, when it cannot be served)."""
    try:
        from ground.web.live import serve
    except ImportError as exc:
        print(f"panodock ground: error: --web needs aiohttp ({exc}); pip install 'panodock[ground]'", file=sys.stderr)
        return None
    try:
        from ground.web.access import token_from_key

        key = pipeline.parts.link.signing.key if pipeline.parts.link and pipeline.parts.link.signing else None
        web = serve(pipeline, address, zones=getattr(args, "web_zones", None),
                    token=token_from_key(key) if key is not None else None)
    except OSError as exc:
        print(f"panodock ground: error: {exc}", file=sys.stderr)
        return None
    text = f"web page {web.url} (read-only); to change parameters open {web.url}#token={web.token}"
    console.line("change", text, web=web.url, token=web.token)
    if args.quiet:  # the token is shown once, at start: never swallowed
        print(text, flush=True)
    return web


def _health_names() -> dict[int, str]:
    from panodock.dialect import mavlink

    return {getattr(mavlink, n): n.removeprefix("PANODOCK_PAD_HEALTH_") for n in dir(mavlink)
            if n.startswith("PANODOCK_PAD_HEALTH_") and isinstance(getattr(mavlink, n), int)}


def check_url(url: str) -> None:
    """ValueError (one line) for a MAVLink URL whose port is not 1..65535."""
    if url.startswith(("udpin:", "udpout:", "tcp:", "tcpin:")):
        host, _, port = url.split(":", 1)[1].rpartition(":")
        if not port.isdigit() or not 1 <= int(port) <= 65535:
            raise ValueError(f"{url}: the port must be 1 to 65535")


def _check_broker(url: str) -> None:
    """ValueError at once when the MQTT broker of ``url`` cannot be reached (a misspelled host, no broker)."""
    import socket
    from urllib.parse import urlparse

    parsed = urlparse(url)
    if parsed.scheme not in ("mqtt", "mqtts", "tcp") or not parsed.hostname:
        raise ValueError(f"--mqtt {url}: use mqtt://HOST[:PORT]")
    port = parsed.port or (8883 if parsed.scheme == "mqtts" else 1883)
    try:
        socket.create_connection((parsed.hostname, port), timeout=3.0).close()
    except OSError as exc:
        raise ValueError(f"--mqtt {url}: broker not reachable ({exc.strerror or exc}); "
                         "or run with --allow-degraded") from None


def main(argv: list[str] | None = None) -> int:
    from panodock.errors import OneLineParser, run_guarded, version

    parser = OneLineParser(prog="panodock-ground", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"panodock-ground {version()}")
    add_arguments(parser)
    return run_guarded("panodock-ground", run, parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
