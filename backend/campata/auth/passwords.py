"""Passwords of people: the policy a new one must meet and its Argon2id hash (RFC 9106), by
argon2-cffi's :class:`~argon2.PasswordHasher` with its default parameters (RFC 9106's second
recommended option: 3 passes over 64 MiB, 4 lanes). Only the encoded hash is stored; a hash made
with older parameters is recomputed at the next successful sign-in (:func:`needs_rehash`).

A password is 12 to 1024 characters (a long passphrase is welcome; the upper bound keeps one
sign-in from costing the server more than any other) and is not the user name.

>>> hashed = hash_password("correct horse battery")
>>> hashed.startswith("$argon2id$")
True
>>> verify_password(hashed, "correct horse battery"), verify_password(hashed, "wrong horse battery")
(True, False)
>>> check_new_password("short", "ada")
Traceback (most recent call last):
...
campata.auth.passwords.WeakPasswordError: a password needs at least 12 characters
"""

from __future__ import annotations

import functools

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError, VerifyMismatchError

MIN_LENGTH = 12
MAX_LENGTH = 1024


class WeakPasswordError(ValueError):
    """A new password that does not meet the policy (maps to 422)."""


@functools.cache
def _hasher() -> PasswordHasher:
    return PasswordHasher()


def check_new_password(password: str, user_name: str) -> str:
    """``password`` when it meets the policy, else :class:`WeakPasswordError` saying why."""
    if len(password) < MIN_LENGTH:
        raise WeakPasswordError(f"a password needs at least {MIN_LENGTH} characters")
    if len(password) > MAX_LENGTH:
        raise WeakPasswordError(f"a password has at most {MAX_LENGTH} characters")
    if password.strip().casefold() == user_name.casefold():
        raise WeakPasswordError("a password must not be the user name")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in password):
        raise WeakPasswordError("a password must not contain control characters")
    return password


def hash_password(password: str) -> str:
    """The encoded Argon2id hash (``$argon2id$v=19$m=...``) of ``password``."""
    return _hasher().hash(password)


def verify_password(hashed: str, password: str) -> bool:
    """Whether ``password`` matches ``hashed``; False for a wrong password or an unreadable hash."""
    if len(password) > MAX_LENGTH:
        return False
    try:
        return _hasher().verify(hashed, password)
    except (VerifyMismatchError, VerificationError, InvalidHashError):
        return False


def needs_rehash(hashed: str) -> bool:
    """Whether ``hashed`` was made with other parameters than today's."""
    try:
        return _hasher().check_needs_rehash(hashed)
    except InvalidHashError:
        return True


@functools.cache
def dummy_hash() -> str:
    """A hash to verify against when the user does not exist or has no password, so that a sign-in
    for an unknown name costs as long as one for a known name (no timing oracle for user names)."""
    return hash_password("campata: no such user, no password")
