"""Who may see and who may change (pure): the bind address, the change token, same-origin checks.

- The page binds to the loopback address unless a non-loopback host is asked for *and* allowed
  (``--web-remote``): the picture of the people around a pad is not for every network by default.
- Reading (the page, its websocket) needs no token. Every change (a parameter set) needs the token
  printed at start, sent as ``Authorization: Bearer TOKEN``: a header a page of another origin cannot
  make a browser send, and no cookie that a browser would add by itself. A pad with a signing key
  derives its token from the key (:func:`token_from_key`: the same after a restart); one without
  makes a new one at every start.
- A state-changing request whose ``Origin`` is not the page's own (scheme, host and port of the
  ``Host`` header) is refused, and so is one without ``Origin``; on a loopback bind the ``Host``
  must be a loopback name (no DNS rebinding). A websocket from another origin is refused too (a
  browser lets any page open one).
"""

from __future__ import annotations

import base64
import hmac
import ipaddress
import secrets
from dataclasses import dataclass
from urllib.parse import urlsplit

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


@dataclass(frozen=True)
class WebAddress:
    host: str
    port: int

    @property
    def loopback(self) -> bool:
        return is_loopback(self.host)

    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"


def is_loopback(host: str) -> bool:
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_web_address(text: str, *, allow_remote: bool = False) -> WebAddress:
    """``PORT``, ``:PORT``, ``HOST:PORT`` or ``[V6]:PORT`` -> the address; ValueError saying why not.

    No host means 127.0.0.1. A host that is not loopback is refused unless ``allow_remote``."""
    raw = text.strip()
    if raw.isdigit():
        host, port_text = "", raw
    elif raw.startswith("["):
        host, _, rest = raw[1:].partition("]")
        port_text = rest.removeprefix(":")
    else:
        host, sep, port_text = raw.rpartition(":")
        if not sep:
            raise ValueError(f"--web {text!r}: give HOST:PORT or PORT (e.g. 127.0.0.1:8080)")
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ValueError(f"--web {text!r}: the port must be 0 to 65535 (0: any free port)")
    host = host or "127.0.0.1"
    if not is_loopback(host) and not allow_remote:
        raise ValueError(f"--web {text!r}: {host} is not a loopback address; the page shows the people around "
                         "the pad to whoever can reach it: add --web-remote to serve it there")
    return WebAddress(host, int(port_text))


def new_token() -> str:
    return secrets.token_urlsafe(18)


def token_from_key(key: bytes) -> str:
    """The change token of a pad with a signing key: the same at every start while the key is, and
    telling nothing about the key (an HMAC of a fixed label under it)."""
    digest = hmac.new(key, b"panodock operator page token", "sha256").digest()
    return base64.urlsafe_b64encode(digest[:18]).decode()


def bearer(header: str | None) -> str | None:
    """The token of an ``Authorization: Bearer TOKEN`` header (None when there is none)."""
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value.strip() else None


def token_matches(given: str | None, token: str) -> bool:
    return given is not None and hmac.compare_digest(given.encode(), token.encode())


def host_allowed(host_header: str | None, bound: WebAddress) -> bool:
    """On a loopback bind only loopback names may be in ``Host`` (anything else is DNS rebinding)."""
    if not host_header:
        return False
    if not bound.loopback:
        return True
    name = urlsplit(f"http://{host_header}").hostname or ""
    return is_loopback(name)


def same_origin(origin: str | None, host_header: str | None) -> bool:
    """``Origin`` names the page's own scheme, host and port (``http://`` + ``Host``)."""
    if not origin or not host_header or origin == "null":
        return False
    parts = urlsplit(origin)
    return parts.scheme == "http" and parts.netloc.lower() == host_header.lower()


def change_refusal(headers: dict[str, str], token: str, bound: WebAddress) -> tuple[int, str] | None:
    """Why a state-changing request with these headers is refused (HTTP status, reason), or None."""
    host = headers.get("Host")
    if not host_allowed(host, bound):
        return 403, f"Host {host!r} is not this page's (served on {bound.url()})"
    if not same_origin(headers.get("Origin"), host):
        return 403, f"Origin {headers.get('Origin')!r} is not this page's: changes come only from the page itself"
    given = bearer(headers.get("Authorization"))
    if given is None:
        return 401, "read-only: a change needs the token printed when the unit started (Authorization: Bearer)"
    if not token_matches(given, token):
        return 403, "wrong token: nothing changed"
    return None


def view_refusal(headers: dict[str, str], bound: WebAddress) -> str | None:
    """Why a read (page or websocket) with these headers is refused, or None (Origin may be absent)."""
    host = headers.get("Host")
    if not host_allowed(host, bound):
        return f"Host {host!r} is not this page's"
    origin = headers.get("Origin")
    if origin is not None and not same_origin(origin, host):
        return f"Origin {origin!r} is not this page's"
    return None
