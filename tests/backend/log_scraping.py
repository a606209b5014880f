"""Log scraping: no secret the tests create ever appears in a log line, during the whole backend suite.

Secrets are remembered where they are made, whoever makes them:

* every ``secrets.token_urlsafe`` of 24 bytes or more: the secret half of each API token
  (:func:`campata.auth.tokens.new_token`), each session cookie value and CSRF token
  (:mod:`campata.auth.store`), the test MinIO's secret key;
* every password hashed or checked (:mod:`campata.auth.passwords`), the wrong ones tried too;
* every NTRIP caster password (:class:`campata.ntrip.client.Credentials`) and its HTTP Basic value.

Log lines are read where they are made:

* every record of every logger of this process (``logging.Logger.handle``), its message, its
  exception and stack text and its extra fields, whatever the handlers, levels and propagation;
  the ``uvicorn`` and ``campata`` loggers are read at every level, also below the level they are
  set to (servers in the tests often run with ``log_level="warning"``, which would hide the
  access log);
* the log file of every server a test starts in a process of its own (``campata serve``, the
  stores' servers: :mod:`tests.backend.servers`), when it stops.

A secret found fails the test during which it was logged (in its teardown), and the session at its
end for what was logged outside any test. The report shows where and the line with the secret
masked, never the secret.

The hooks and the fixture are imported into ``tests/backend/conftest.py``.
"""

from __future__ import annotations

import base64
import contextlib
import logging
import secrets
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote, quote_plus

import pytest

MIN_SECRET_CHARS = 8
"""Shorter values (a test's ``"pw"``) would be found in unrelated text; none of the secrets above is."""
_WINDOW = MIN_SECRET_CHARS
_ALWAYS_READ = ("uvicorn", "campata")


@dataclass(frozen=True)
class Leak:
    test: str
    source: str
    kind: str
    line: str
    """The log line with every secret in it masked."""


class SecretRegistry:
    """The secrets seen so far, each under the forms it could be logged in, and what was found."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._forms: dict[str, str] = {}
        """form -> kind of secret."""
        self._windows: set[str] = set()
        self.leaks: list[Leak] = []
        self.reported: set[int] = set()
        """Indexes in ``leaks`` of those that have failed a test already."""
        self.test = "(outside any test)"

    def remember(self, value: str | None, kind: str) -> None:
        if not isinstance(value, str) or len(value) < MIN_SECRET_CHARS:
            return
        forms = {value, quote(value, safe=""), quote_plus(value), base64.b64encode(value.encode()).decode()}
        with self._lock:
            for form in forms:
                if len(form) >= MIN_SECRET_CHARS and form not in self._forms:
                    self._forms[form] = kind
                    self._windows.add(form[:_WINDOW])

    def found_in(self, text: str) -> list[tuple[str, str]]:
        """(form, kind) of each secret in ``text``."""
        windows = self._windows
        starts = {text[i:i + _WINDOW] for i in range(len(text) - _WINDOW + 1)} & windows
        if not starts:
            return []
        with self._lock:
            forms = [(form, kind) for form, kind in self._forms.items() if form[:_WINDOW] in starts and form in text]
        return forms

    def scan(self, text: str, source: str) -> None:
        found = self.found_in(text)
        if not found:
            return
        masked = text
        for form, kind in sorted(found, key=lambda f: -len(f[0])):
            masked = masked.replace(form, f"<{kind}>")
        leak = Leak(self.test, source, ", ".join(sorted({kind for _, kind in found})), masked.strip()[:2000])
        with self._lock:
            self.leaks.append(leak)


REGISTRY = SecretRegistry()


def scan_log_file(path: Path, source: str) -> None:
    """Read a server's log file for secrets (called when the server stops)."""
    try:
        text = Path(path).read_text("utf-8", "replace")
    except OSError:
        return
    for line in text.splitlines():
        REGISTRY.scan(line, f"{source} ({Path(path).name})")


@contextlib.contextmanager
def leaks_expected() -> Iterator[list[Leak]]:
    """The leaks recorded inside the block, taken as expected (for the plugin's own tests)."""
    start = len(REGISTRY.leaks)
    found: list[Leak] = []
    yield found
    found += _unreported(lambda leak: True, start)


# ---- where secrets are made ---------------------------------------------------------------------


def _remember_secrets() -> None:
    token_urlsafe = secrets.token_urlsafe

    def remembered_token_urlsafe(nbytes: int | None = None) -> str:
        value = token_urlsafe(nbytes)
        if nbytes is None or nbytes >= 24:
            REGISTRY.remember(value, "token secret")
        return value

    secrets.token_urlsafe = remembered_token_urlsafe  # type: ignore[assignment]

    from campata.auth import passwords

    hash_password, verify_password = passwords.hash_password, passwords.verify_password

    def remembered_hash_password(password: str) -> str:
        REGISTRY.remember(password, "password")
        return hash_password(password)

    def remembered_verify_password(hashed: str, password: str) -> bool:
        REGISTRY.remember(password, "password")
        return verify_password(hashed, password)

    passwords.hash_password = remembered_hash_password  # type: ignore[assignment]
    passwords.verify_password = remembered_verify_password  # type: ignore[assignment]

    from campata.ntrip.client import Credentials

    post_init = Credentials.__post_init__

    def remembered_post_init(self: Credentials) -> None:
        REGISTRY.remember(self.password, "caster password")
        REGISTRY.remember(f"{self.username}:{self.password}", "caster credentials")
        post_init(self)

    Credentials.__post_init__ = remembered_post_init  # type: ignore[method-assign]


# ---- where log lines are made -------------------------------------------------------------------

_STANDARD_ATTRIBUTES = set(vars(logging.makeLogRecord({}))) | {"message", "asctime"}
_exception_text = logging.Formatter()


def _record_text(record: logging.LogRecord) -> str:
    try:
        parts = [record.getMessage()]
    except Exception:  # noqa: BLE001 - a bad format string: read its parts
        parts = [str(record.msg), repr(record.args)]
    if record.exc_info:
        parts.append(_exception_text.formatException(record.exc_info))
    elif record.exc_text:
        parts.append(record.exc_text)
    if record.stack_info:
        parts.append(record.stack_info)
    parts += [f"{key}={value!r}" for key, value in vars(record).items() if key not in _STANDARD_ATTRIBUTES]
    return "\n".join(parts)


def _read_every_record() -> None:
    handle, is_enabled_for = logging.Logger.handle, logging.Logger.isEnabledFor

    def reading_is_enabled_for(self: logging.Logger, level: int) -> bool:
        return self.name.startswith(_ALWAYS_READ) or is_enabled_for(self, level)

    def reading_handle(self: logging.Logger, record: logging.LogRecord) -> None:
        REGISTRY.scan(_record_text(record), f"logger {record.name!r} {record.levelname}")
        if is_enabled_for(self, record.levelno):
            handle(self, record)

    logging.Logger.isEnabledFor = reading_is_enabled_for  # type: ignore[method-assign]
    logging.Logger.handle = reading_handle  # type: ignore[method-assign]


# ---- pytest hooks (imported into tests/backend/conftest.py) -------------------------------------


def pytest_configure(config: pytest.Config) -> None:
    _remember_secrets()
    _read_every_record()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item) -> Iterator[None]:
    REGISTRY.test = item.nodeid
    yield
    REGISTRY.test = "(outside any test)"


@pytest.fixture(autouse=True)
def no_secret_in_any_log_line(request: pytest.FixtureRequest) -> Iterator[None]:
    """Fails the test (in its teardown) when a secret was logged while it ran."""
    yield
    leaks = _unreported(lambda leak: leak.test == request.node.nodeid)
    if leaks:
        pytest.fail(_describe(leaks), pytrace=False)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """What no test's teardown reported (logged by a fixture of wider scope, or at its end)."""
    leaks = _unreported(lambda leak: True)
    if not leaks:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_sep("=", "secrets in log lines", red=True)
        reporter.write_line(_describe(leaks))
    session.exitstatus = pytest.ExitCode.TESTS_FAILED


def _unreported(which, start: int = 0) -> list[Leak]:  # type: ignore[no-untyped-def]
    chosen = [(i, leak) for i, leak in enumerate(REGISTRY.leaks)
              if i >= start and i not in REGISTRY.reported and which(leak)]
    REGISTRY.reported.update(i for i, _ in chosen)
    return [leak for _, leak in chosen]


def _describe(leaks: list[Leak]) -> str:
    lines = [f"{len(leaks)} log line(s) with a secret in them:"]
    for leak in leaks[:20]:
        lines.append(f"  [{leak.kind}] {leak.source}, during {leak.test}:\n    {leak.line}")
    return "\n".join(lines)
