"""The users file: salted scrypt hashes, roles, refusal of plain-text passwords and unknown keys."""

from __future__ import annotations

import pytest

from scraperflow.errors import InputError
from scraperflow.live.users import Role, hash_password, load_users, verify_password


def test_hash_and_verify():
    h = hash_password("s3cret")
    assert h.startswith("scrypt$16384$8$1$") and "s3cret" not in h
    assert verify_password("s3cret", h)
    assert not verify_password("s3cret ", h) and not verify_password("", h)
    assert hash_password("s3cret") != h  # salted


def test_verify_rejects_malformed_hashes():
    for bad in ("", "plain", "md5$1$2$3$4$5", "scrypt$x$8$1$AAAA$AAAA"):
        assert not verify_password("x", bad)


def test_empty_password_refused():
    with pytest.raises(ValueError):
        hash_password("")


def test_load_users(tmp_path):
    p = tmp_path / "users.toml"
    p.write_text(f'[users.plc]\nrole = "telemetry"\npassword = "{hash_password("a")}"\n'
                 f'[users.eng]\nrole = "engineer"\npassword = "{hash_password("b")}"\n')
    users = load_users(p)
    assert users["plc"].role is Role.TELEMETRY and users["eng"].role is Role.ENGINEER
    assert verify_password("a", users["plc"].password_hash)


@pytest.mark.parametrize("text, match", [
    ('[users.plc]\nrole = "telemetry"\npassword = "plain-text"\n', "plain-text passwords are refused"),
    ('[users.plc]\nrole = "admin"\npassword = "scrypt$1$2$3$4$5"\n', "role must be one of"),
    ('[users.plc]\nrole = "telemetry"\npassword = "scrypt$1$2$3$4$5"\ngroup = "x"\n', "takes exactly"),
    ('[server]\nport = 1\n', "unknown key"),
    ('', "no users"),
    ('[users\n', "cannot read"),
])
def test_load_users_invalid(tmp_path, text, match):
    p = tmp_path / "users.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        load_users(p)
