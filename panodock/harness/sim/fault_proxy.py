"""A UDP proxy that makes a link bad on purpose: loss, delay and jitter, duplication, reordering,
corruption and outages, seeded, on the clock (so it runs in lockstep with the closed loop).

It sits between a ``udpout`` client (the pad, the simulated PX4) and a ``udpin`` server (the air
unit): the client sends to :attr:`FaultProxy.port`, the proxy forwards to the server, and the
server's replies (to the last sender: the proxy) go back to the client. Faults act in both
directions, each direction with its own random stream; outages cut both at once.

Faults are written as a spec string, one clause per link::

    pad:loss=0.3,delay=0.2,jitter=0.05;fcu:loss=0.1,outage=1.5,every=8

Keys: ``loss``, ``dup``, ``reorder``, ``corrupt`` (probabilities per datagram), ``delay``,
``jitter`` (seconds; the delay of a datagram is ``delay + U(0, jitter)``, order kept),
``reorder_s`` (how long a reordered datagram is held back, default 0.05), ``outage`` (seconds of
each outage), ``every`` (seconds between outage starts; 0 = a single outage), ``at`` (seconds
after the proxy starts that the first outage begins).
"""

from __future__ import annotations

import heapq
import math
import random
import socket
import threading
from dataclasses import dataclass, field, fields

from panodock.clock import Clock, RealClock

LINK_NAMES = ("pad", "fcu")
POLL_PERIOD_S = 0.005
DUPLICATE_GAP_S = 0.001
_KEYS = {"loss": "loss", "delay": "delay_s", "jitter": "jitter_s", "dup": "duplicate",
         "reorder": "reorder", "reorder_s": "reorder_s", "corrupt": "corrupt", "outage": "outage_s",
         "every": "outage_every_s", "at": "outage_at_s"}
_PROBABILITIES = ("loss", "duplicate", "reorder", "corrupt")


class FaultSpecError(ValueError):
    """A fault spec that cannot be used (the message names the clause and the key)."""


@dataclass(frozen=True)
class LinkFaults:
    """What goes wrong on one link (see the module docstring for the meaning of each field)."""

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_s: float = 0.05
    corrupt: float = 0.0
    outage_s: float = 0.0
    outage_every_s: float = 0.0
    outage_at_s: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise FaultSpecError(f"{f.name}: expected a finite number, got {value!r}")
            if value < 0:
                raise FaultSpecError(f"{f.name}: must be >= 0, got {value}")
            if f.name in _PROBABILITIES and value > 1:
                raise FaultSpecError(f"{f.name}: a probability must be in [0, 1], got {value}")
            if f.name.endswith("_s") and value > 3600:
                raise FaultSpecError(f"{f.name}: {value} s is more than an hour")
        if 0 < self.outage_every_s < self.outage_s:
            raise FaultSpecError(f"outage {self.outage_s} s longer than its period every={self.outage_every_s} s")

    @property
    def clean(self) -> bool:
        return self == LinkFaults()

    def in_outage(self, since_start: float) -> bool:
        """Whether the link is cut ``since_start`` seconds after the proxy started."""
        if self.outage_s <= 0:
            return False
        rel = since_start - self.outage_at_s
        if rel < 0:
            return False
        if self.outage_every_s > 0:
            rel %= self.outage_every_s
        return rel < self.outage_s

    def describe(self) -> str:
        """The spec clause body (``loss=0.3,delay=0.2``) of the non-default fields."""
        default = LinkFaults()
        names = {attr: key for key, attr in _KEYS.items()}
        return ",".join(f"{names[f.name]}={getattr(self, f.name):g}" for f in fields(self)
                        if getattr(self, f.name) != getattr(default, f.name)) or "none"


@dataclass(frozen=True)
class FaultPlan:
    """Faults per link; None = the link runs clean, without a proxy."""

    pad: LinkFaults | None = None
    fcu: LinkFaults | None = None

    def describe(self) -> str:
        parts = [f"{name}:{faults.describe()}" for name, faults in (("pad", self.pad), ("fcu", self.fcu))
                 if faults is not None]
        return ";".join(parts) or "none"


def parse_faults(text: str) -> FaultPlan:
    """A :class:`FaultPlan` from ``pad:loss=0.3,delay=0.2;fcu:loss=0.1`` (see the module docstring)."""
    if not isinstance(text, str):
        raise FaultSpecError(f"a fault spec is a string, got {type(text).__name__}")
    links: dict[str, LinkFaults] = {}
    for clause in (c.strip() for c in text.split(";")):
        if not clause or clause == "none":
            continue
        name, sep, body = clause.partition(":")
        name = name.strip()
        if not sep or name not in LINK_NAMES:
            raise FaultSpecError(f"{clause!r}: a clause is LINK:key=value,... with LINK one of "
                                 f"{', '.join(LINK_NAMES)}")
        if name in links:
            raise FaultSpecError(f"{clause!r}: link {name} given twice")
        values: dict[str, float] = {}
        for item in (i.strip() for i in body.split(",")):
            if not item:
                continue
            key, eq, raw = item.partition("=")
            key = key.strip()
            if not eq or key not in _KEYS:
                raise FaultSpecError(f"{name}: {item!r}: expected key=value with key one of {', '.join(_KEYS)}")
            try:
                value = float(raw)
            except ValueError:
                raise FaultSpecError(f"{name}: {key}={raw!r} is not a number") from None
            values[_KEYS[key]] = value
        try:
            links[name] = LinkFaults(**values)
        except FaultSpecError as exc:
            raise FaultSpecError(f"{name}: {exc}") from None
    return FaultPlan(**links)


@dataclass
class DirectionStats:
    received: int = 0
    delivered: int = 0
    lost: int = 0
    outage_dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    corrupted: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class FaultModel:
    """What happens to each datagram of one direction (pure and seeded: no sockets, no clock).

    ``route(t, data)`` returns the deliveries ``(release_time, bytes, intact)`` for a datagram
    that arrived at ``t`` (``t0`` is when the proxy started, for the outage schedule).
    """

    def __init__(self, faults: LinkFaults, rng: random.Random, t0: float) -> None:
        self.faults = faults
        self.rng = rng
        self.t0 = t0
        self.stats = DirectionStats()
        self._last_release = -math.inf

    def in_outage(self, t: float) -> bool:
        return self.faults.in_outage(t - self.t0)

    def route(self, t: float, data: bytes) -> list[tuple[float, bytes, bool]]:
        f, rng, stats = self.faults, self.rng, self.stats
        stats.received += 1
        if self.in_outage(t):
            stats.outage_dropped += 1
            return []
        # draw every random number in a fixed order so that one fault does not shift the others
        lost, dup, reorder, corrupt = (rng.random() < f.loss, rng.random() < f.duplicate,
                                       rng.random() < f.reorder, rng.random() < f.corrupt)
        jitter = rng.uniform(0.0, f.jitter_s) if f.jitter_s > 0 else 0.0
        if lost:
            stats.lost += 1
            return []
        intact = True
        if corrupt and data:
            buf = bytearray(data)
            buf[rng.randrange(len(buf))] ^= rng.randrange(1, 256)
            data, intact = bytes(buf), False
            stats.corrupted += 1
        release = t + f.delay_s + jitter
        if reorder:
            stats.reordered += 1
            release += f.reorder_s  # later datagrams overtake this one
        else:
            release = max(release, self._last_release)  # jitter alone keeps the order
            self._last_release = release
        out = [(release, data, intact)]
        if dup:
            stats.duplicated += 1
            out.append((release + DUPLICATE_GAP_S, data, intact))
        return out


@dataclass(order=True)
class _Queued:
    release: float
    order: int
    to_server: bool = field(compare=False)
    data: bytes = field(compare=False)
    intact: bool = field(compare=False)


class FaultProxy:
    """The proxy of one link (see the module docstring); ``port`` is where the client sends.

    Parameters
    ----------
    server
        (host, port) of the ``udpin`` side.
    faults
        What goes wrong.
    clock
        The clock the proxy thread polls and sleeps on (register-aware, like every loop here).
    seed, name
        The random streams are seeded with ``seed`` and ``name`` (one per direction).
    """

    def __init__(self, server: tuple[str, int], faults: LinkFaults, *, clock: Clock | None = None,
                 seed: int = 0, name: str = "link", poll_period_s: float = POLL_PERIOD_S) -> None:
        if not 0 < poll_period_s <= 0.1:
            raise ValueError(f"poll_period_s must be in (0, 0.1] s, got {poll_period_s}")
        self.name = name
        self.server = server
        self.faults = faults
        self.clock = clock or RealClock()
        self._poll = poll_period_s
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._front.setblocking(False)
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        self._back.setblocking(False)
        self._client: tuple[str, int] | None = None
        t0 = self.clock.now()
        self.started_at = t0
        self.to_server = FaultModel(faults, random.Random(f"{seed}:{name}:to-server"), t0)
        self.to_client = FaultModel(faults, random.Random(f"{seed}:{name}:to-client"), t0)
        self.last_intact_to_server: float | None = None
        self._queue: list[_Queued] = []
        self._order = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"fault-proxy-{name}", daemon=True)

    @property
    def port(self) -> int:
        return int(self._front.getsockname()[1])

    def start(self) -> FaultProxy:
        t0 = self.clock.now()
        self.started_at = self.to_server.t0 = self.to_client.t0 = t0
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._front.close()
        self._back.close()

    def in_outage(self, t: float) -> bool:
        return self.to_server.in_outage(t)

    def silent_for(self, t: float) -> float:
        """Seconds since an intact datagram last reached the server (inf before the first)."""
        last = self.last_intact_to_server
        return math.inf if last is None else max(0.0, t - last)

    def stats(self) -> dict[str, object]:
        with self._lock:
            return {"faults": self.faults.describe(), "to_server": self.to_server.stats.as_dict(),
                    "to_client": self.to_client.stats.as_dict()}

    # -- the loop ----------------------------------------------------------------------------
    def _run(self) -> None:
        clock = self.clock
        clock.register()
        try:
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                now = clock.now()
                with self._lock:
                    self._receive(self._front, True, now)
                    self._receive(self._back, False, now)
                    self._release(now)
                    wake = now + self._poll
                    if self._queue:
                        wake = min(wake, max(self._queue[0].release, now))
                if wake <= now:
                    continue
                clock.sleep_until(wake)
        finally:
            clock.unregister()

    def _receive(self, sock: socket.socket, to_server: bool, now: float) -> None:
        model = self.to_server if to_server else self.to_client
        while True:
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # ICMP port unreachable from an earlier send
                continue
            except OSError:
                return
            if to_server:
                self._client = addr
            for release, payload, intact in model.route(now, data):
                self._order += 1
                heapq.heappush(self._queue, _Queued(release, self._order, to_server, payload, intact))

    def _release(self, now: float) -> None:
        while self._queue and self._queue[0].release <= now:
            item = heapq.heappop(self._queue)
            model = self.to_server if item.to_server else self.to_client
            try:
                if item.to_server:
                    self._back.sendto(item.data, self.server)
                elif self._client is not None:
                    self._front.sendto(item.data, self._client)
                else:
                    continue
            except OSError:
                continue  # nobody listening (the server is restarting)
            model.stats.delivered += 1
            if item.to_server and item.intact:
                self.last_intact_to_server = now

