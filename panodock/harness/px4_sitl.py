"""Real PX4 SITL (SIH quadrotor, headless) for the harness: find it, start a fresh vehicle per
flight, read SIH's ground truth, stop it.

Where it is looked for, in order: ``$PANODOCK_PX4_SITL``, ``<repo>/../shared/px4-sitl``,
``/work/shared/px4-sitl``. The build's ``bin/px4-*`` command aliases are symbolic links to
``bin/px4`` in a PX4 build tree; a copy that lost them (plain 3-byte files reading ``px4``, not
executable) cannot run PX4's start-up script, so :func:`runnable_tree` makes a private copy with the
links restored (once, under ``~/.cache/panodock``) and uses that.

Each :func:`start_instance` is a factory-fresh vehicle (new work dir: parameters, dataman, logs);
instance ``i`` uses PX4's ports ``14540+i`` (API link, a companion listens with
``udpin:0.0.0.0:14540+i``), ``18570+i`` (PX4's end of the GCS link) and ``19410+i`` (SIH's display
link, where PX4 streams the true state as HIL_STATE_QUATERNION). :class:`TruthFeed` turns that
stream into local NED metres from where the vehicle booted (the pad).
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from panodock.errors import CliError

REPO = Path(__file__).resolve().parents[2]
ENV_VAR = "PANODOCK_PX4_SITL"
CACHE = Path(os.environ.get("XDG_CACHE_HOME", "~/.cache")).expanduser() / "panodock"
EARTH_RADIUS_M = 6_371_000.0
API_PORT, GCS_PORT, TRUTH_PORT = 14540, 18570, 19410
API_LOCAL_PORT = 14580  # PX4's end of the API link
MAX_OWN_API_PORT_INSTANCE = 9  # above it PX4 sends every instance's API link to 14549


class Px4SitlMissing(CliError):
    """No PX4 SITL build where it was looked for."""


def candidate_paths() -> list[Path]:
    found = [Path(os.environ[ENV_VAR]).expanduser()] if os.environ.get(ENV_VAR) else []
    return found + [REPO.parent / "shared" / "px4-sitl", Path("/work/shared/px4-sitl")]


def find_px4_sitl(looked: list[Path] | None = None) -> Path:
    """The PX4 SITL build's folder (it holds ``run-sih`` and ``bin/px4``), or :class:`Px4SitlMissing`."""
    looked = candidate_paths() if looked is None else looked
    for path in looked:
        if (path / "run-sih").is_file() and (path / "bin" / "px4").is_file():
            return path
    raise Px4SitlMissing("real PX4 SITL not found; looked in " + ", ".join(str(p) for p in looked)
                         + f" (set {ENV_VAR} to the folder holding run-sih)")


def _lost_links(bin_dir: Path) -> list[Path]:
    stubs = []
    for path in sorted(bin_dir.glob("px4-*")):
        if path.is_symlink() or not path.is_file() or path.stat().st_size > 16:
            continue
        if path.read_bytes().strip() == b"px4":
            stubs.append(path)
    return stubs


def runnable_tree(source: Path, cache: Path = CACHE) -> Path:
    """``source`` itself when it can run, else a cached copy with its command links restored."""
    if not _lost_links(source / "bin"):
        return source
    stamp = source / "bin" / "px4"
    key = hashlib.sha256(f"{source.resolve()}:{stamp.stat().st_size}:{stamp.stat().st_mtime_ns}".encode())
    target = cache / f"px4-sitl-{key.hexdigest()[:12]}"
    if (target / ".complete").is_file():
        return target
    partial = target.with_name(target.name + f".partial-{os.getpid()}")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source, partial, symlinks=True)
    for path in [partial] + [p for p in partial.rglob("*") if p.is_dir()]:
        path.chmod(path.stat().st_mode | 0o700)
    for stub in _lost_links(partial / "bin"):
        stub.chmod(0o644)
        stub.unlink()
        stub.symlink_to("px4")
    for script in ("run-sih", "bin/px4"):
        (partial / script).chmod(0o755)
    (partial / ".complete").touch()
    try:
        partial.rename(target)
    except OSError:  # another process finished the same copy first
        shutil.rmtree(partial, ignore_errors=True)
    return target


@dataclass(frozen=True)
class SitlInstance:
    """One running PX4 SITL vehicle."""

    pid: int
    instance: int
    sys_id: int
    workdir: Path
    log: Path

    @property
    def fcu_url(self) -> str:
        """A companion's end of PX4's API link. Instances above 9 all send that link to 14549 (PX4's
        start-up script), so a companion of one of them sends to PX4's own port instead (PX4 answers
        whoever last sent to it on the link)."""
        if self.instance > MAX_OWN_API_PORT_INSTANCE:
            return f"udpout:127.0.0.1:{API_LOCAL_PORT + self.instance}"
        return f"udpin:0.0.0.0:{API_PORT + self.instance}"

    @property
    def gcs_url(self) -> str:
        """A ground station's end of PX4's GCS link (PX4 answers whoever last sent to it)."""
        return f"udpout:127.0.0.1:{GCS_PORT + self.instance}"

    @property
    def truth_port(self) -> int:
        return TRUTH_PORT + self.instance


def parse_start_line(text: str) -> dict[str, str]:
    """``pid=… instance=… api_port=… sys_id=… workdir=… log=…`` as a dict."""
    fields = dict(part.split("=", 1) for part in text.split() if "=" in part)
    missing = {"pid", "instance", "sys_id", "workdir", "log"} - set(fields)
    if missing:
        raise RuntimeError(f"run-sih printed {text.strip()!r}: missing {sorted(missing)}")
    return fields


def start_instance(instance: int = 0, *, root: Path | None = None, timeout_s: float = 60.0) -> SitlInstance:
    """Start a factory-fresh PX4 SITL vehicle and return once it sends on its API port."""
    tree = runnable_tree(root or find_px4_sitl())
    own_port = instance <= MAX_OWN_API_PORT_INSTANCE  # run-sih waits on 14540+i, not PX4's port above 9
    done = subprocess.run([str(tree / "run-sih"), "-i", str(instance)] + ([] if own_port else ["--no-wait"]),
                          capture_output=True, text=True, timeout=timeout_s)
    if done.returncode != 0:
        raise RuntimeError(f"PX4 SITL instance {instance} did not start: {done.stderr.strip() or done.stdout}")
    fields = parse_start_line(done.stdout.strip().splitlines()[-1])
    sitl = SitlInstance(pid=int(fields["pid"]), instance=int(fields["instance"]), sys_id=int(fields["sys_id"]),
                        workdir=Path(fields["workdir"]), log=Path(fields["log"]))
    share_priority(sitl.pid)
    if not own_port and not _sends_on(sitl.truth_port, timeout_s=min(30.0, timeout_s)):
        stop_instance(sitl, keep_workdir=True)
        raise RuntimeError(f"PX4 SITL instance {instance} sent nothing on UDP {sitl.truth_port} within 30 s; "
                           f"see {sitl.log}")
    return sitl


def share_priority(pid: int) -> None:
    """Give process ``pid`` this process's raised priority, if it has one. PX4 runs in a session of
    its own (run-sih's setsid), and with the scheduler's autogroups a session's share of the CPU is
    its autogroup's niceness, which the process niceness alone does not set."""
    niceness = os.nice(0)
    if niceness >= 0:
        return
    for path in (Path("/proc/self/autogroup"), Path(f"/proc/{pid}/autogroup")):
        try:
            path.write_text(str(niceness))
        except OSError:  # no autogroups, or not allowed: the process niceness is what there is
            pass


def _sends_on(port: int, *, timeout_s: float) -> bool:
    """Whether a datagram arrives on 127.0.0.1:``port`` within ``timeout_s``."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", port))
        sock.settimeout(timeout_s)
        try:
            sock.recvfrom(512)
        except socket.timeout:
            return False
    return True


LOGS_ENV_VAR = "PANODOCK_PX4_LOGS"


def kept_logs_folder() -> Path | None:
    """Where stopped vehicles' flight logs are kept (``$PANODOCK_PX4_LOGS``), or None: not kept."""
    folder = os.environ.get(LOGS_ENV_VAR)
    return Path(folder).expanduser() if folder else None


def stop_instance(sitl: SitlInstance, *, keep_workdir: bool = False, keep_logs_in: Path | None = None,
                  timeout_s: float = 5.0) -> None:
    """Stop the vehicle's whole process group (TERM, then KILL) and remove its work dir; with
    ``keep_logs_in``, its ULog files and ``px4.log`` are first copied to a folder there named
    after the work dir."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(sitl.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and _alive(sitl.pid):
            time.sleep(0.05)
        if not _alive(sitl.pid):
            break
    if keep_logs_in is not None:
        target = keep_logs_in / sitl.workdir.name
        target.mkdir(parents=True, exist_ok=True)
        for path in [sitl.log, *sitl.workdir.glob("rootfs/log/*/*.ulg")]:
            if path.is_file():
                shutil.copy2(path, target / path.name)
    if not keep_workdir:
        shutil.rmtree(sitl.workdir, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.killpg(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass(frozen=True)
class TruthSample:
    """SIH's true state in local NED metres from the boot position, on the receiver's clock."""

    t: float
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]


def ned_from_geodetic(lat_e7: int, lon_e7: int, alt_mm: int, origin: tuple[int, int, int]) -> tuple[float, float, float]:
    """Flat-earth NED metres of a HIL_STATE_QUATERNION fix from ``origin`` (lat_e7, lon_e7, alt_mm)."""
    lat0 = math.radians(origin[0] * 1e-7)
    north = math.radians((lat_e7 - origin[0]) * 1e-7) * EARTH_RADIUS_M
    east = math.radians((lon_e7 - origin[1]) * 1e-7) * EARTH_RADIUS_M * math.cos(lat0)
    return north, east, -(alt_mm - origin[2]) / 1000.0


class TruthFeed:
    """Listens on SIH's display link and keeps the newest true state (a thread)."""

    def __init__(self, port: int, *, clock=time.monotonic) -> None:
        from pymavlink import mavutil

        self._conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
        self._clock = clock
        self._origin: tuple[int, int, int] | None = None
        self._latest: TruthSample | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sih-truth", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self._conn.recv_match(type="HIL_STATE_QUATERNION", blocking=True, timeout=0.2)
            if msg is None:
                continue
            self.accept(msg.lat, msg.lon, msg.alt, msg.vx, msg.vy, msg.vz)

    def accept(self, lat: int, lon: int, alt: int, vx: int, vy: int, vz: int) -> None:
        """Take one fix (HIL_STATE_QUATERNION units: degE7, mm, cm/s); the first one is the origin."""
        with self._lock:
            if self._origin is None:
                self._origin = (lat, lon, alt)
            position = ned_from_geodetic(lat, lon, alt, self._origin)
            self._latest = TruthSample(self._clock(), position, (vx / 100.0, vy / 100.0, vz / 100.0))

    def latest(self) -> TruthSample | None:
        with self._lock:
            return self._latest

    def wait(self, timeout_s: float = 10.0) -> TruthSample:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            sample = self.latest()
            if sample is not None:
                return sample
            time.sleep(0.02)
        raise RuntimeError("no HIL_STATE_QUATERNION from PX4's SIH display link")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._conn.close()
