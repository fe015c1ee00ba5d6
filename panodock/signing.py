"""MAVLink 2 signing keys: loading a 32-byte shared key from a file, and making one."""

from __future__ import annotations

import os
import secrets
import stat
from dataclasses import dataclass, field
from pathlib import Path

from panodock.dialect import mavlink

KEY_LEN = 32
# SiK radios inject RADIO_STATUS unsigned; it is the only message accepted without a signature.
DEFAULT_UNSIGNED_IDS = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


class KeyFileError(ValueError):
    """A signing key file is missing, unreadable, of the wrong size or too open."""


@dataclass(frozen=True)
class SigningConfig:
    """How one link signs: the key, whether to sign what it sends, what it accepts unsigned."""

    key: bytes
    sign_outgoing: bool = True
    allow_unsigned_ids: frozenset[int] = field(default=DEFAULT_UNSIGNED_IDS)
    link_id: int = 0

    def __post_init__(self) -> None:
        if len(self.key) != KEY_LEN:
            raise ValueError(f"signing key must be {KEY_LEN} bytes, got {len(self.key)}")


def load_key(path: str | os.PathLike[str], *, check_permissions: bool = True) -> bytes:
    """Read a key file: 32 raw bytes, or 64 hexadecimal characters (whitespace ignored).

    Refuses a key file that group or others can read (like ssh does for private keys).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
        raw = p.read_bytes()
    except OSError as exc:
        raise KeyFileError(f"{p}: cannot read signing key: {exc.strerror or exc}") from exc
    if check_permissions and mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeyFileError(f"{p}: signing key is accessible by group/others (mode "
                           f"{stat.S_IMODE(mode):04o}); run chmod 600 {p}")
    if len(raw) == KEY_LEN:
        return raw
    text = raw.decode("ascii", errors="replace").strip()
    if len(text) == 2 * KEY_LEN:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    raise KeyFileError(f"{p}: signing key must be {KEY_LEN} raw bytes or {2 * KEY_LEN} hex "
                       f"characters, found {len(raw)} bytes")


def write_new_key(path: str | os.PathLike[str], *, overwrite: bool = False) -> bytes:
    """Create a random key file (hex, mode 0600). Refuses to replace an existing one unless told."""
    p = Path(path)
    if p.exists() and not overwrite:
        raise KeyFileError(f"{p}: exists; refusing to overwrite a signing key")
    key = secrets.token_bytes(KEY_LEN)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
    os.chmod(p, 0o600)
    return key
