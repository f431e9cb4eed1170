"""Users of the live server: roles, and passwords stored as salted scrypt hashes (a TOML file).

The users file::

    # scraperflow serve --users users.toml
    [users.face-plc]
    role = "telemetry"          # telemetry | engineer | readonly
    password = "scrypt$16384$8$1$<salt, base64>$<hash, base64>"

A hash line comes from ``scraperflow serve --hash-password`` (reads the password on stdin) or
:func:`hash_password`. A plain-text password in the file is refused.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import os
import tomllib
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from scraperflow.errors import InputError

#: scrypt cost: N, r, p (RFC 7914; N = 2^14 is the interactive-login figure of the RFC, ~16 MB)
SCRYPT_N, SCRYPT_R, SCRYPT_P = 2 ** 14, 8, 1
_SALT_BYTES = 16
_KEY_BYTES = 32


class Role(Enum):
    """What a user may do: write telemetry, write the engineer's settings, or only read."""

    TELEMETRY = "telemetry"
    ENGINEER = "engineer"
    READONLY = "readonly"


@dataclass(frozen=True)
class UserRecord:
    name: str
    role: Role
    password_hash: str


def hash_password(password: str, *, salt: bytes | None = None) -> str:
    """A salted scrypt hash of ``password``: ``scrypt$N$r$p$salt$hash`` (base64 fields)."""
    if not password:
        raise ValueError("an empty password is not allowed")
    salt = os.urandom(_SALT_BYTES) if salt is None else salt
    key = hashlib.scrypt(password.encode("utf-8"), salt=salt, n=SCRYPT_N, r=SCRYPT_R, p=SCRYPT_P, dklen=_KEY_BYTES)
    b64 = lambda b: base64.b64encode(b).decode("ascii")  # noqa: E731
    return f"scrypt${SCRYPT_N}${SCRYPT_R}${SCRYPT_P}${b64(salt)}${b64(key)}"


def verify_password(password: str, stored: str) -> bool:
    """True when ``password`` matches the stored hash (constant-time comparison)."""
    try:
        kind, n, r, p, salt, key = stored.split("$")
        if kind != "scrypt":
            return False
        salt_b, key_b = base64.b64decode(salt), base64.b64decode(key)
        got = hashlib.scrypt(password.encode("utf-8"), salt=salt_b, n=int(n), r=int(r), p=int(p), dklen=len(key_b),
                             maxmem=256 * 1024 * 1024)
    except (ValueError, TypeError):
        return False
    return hmac.compare_digest(got, key_b)


def load_users(path: str | Path) -> dict[str, UserRecord]:
    """Read a users file (see the module docstring).

    Raises
    ------
    InputError
        Unreadable file, unknown role, a missing or plain-text password, unknown keys.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise InputError(f"--users: cannot read {path}: {err}") from None
    extra = set(data) - {"users"}
    if extra:
        raise InputError(f"--users {path.name}: unknown key(s) {', '.join(sorted(extra))} (only [users.NAME] tables)")
    out = {}
    for name, entry in (data.get("users") or {}).items():
        if not isinstance(entry, dict) or set(entry) - {"role", "password"}:
            raise InputError(f"--users {path.name}: users.{name} takes exactly role and password")
        try:
            role = Role(entry.get("role"))
        except ValueError:
            raise InputError(f"--users {path.name}: users.{name}.role must be one of "
                             f"{', '.join(r.value for r in Role)}, got {entry.get('role')!r}") from None
        pw = entry.get("password")
        if not isinstance(pw, str) or not pw.startswith("scrypt$") or pw.count("$") != 5:
            raise InputError(f"--users {path.name}: users.{name}.password must be a scrypt hash from "
                             "'scraperflow serve --hash-password' (plain-text passwords are refused)")
        out[name] = UserRecord(name, role, pw)
    if not out:
        raise InputError(f"--users {path.name}: no users defined")
    return out
