"""A local NTRIP caster for the relay tests, serving the RTCM 3 frames of a real base-station log.

The caster runs on 127.0.0.1 (free port) in its own thread and event loop, so both asyncio tests
and FastAPI's TestClient can talk to it. It speaks NTRIP 1.0 (``ICY 200 OK``, raw bytes) and 2.0
(``HTTP/1.1 200 OK``, chunked body whose chunk boundaries cut through frames), checks HTTP Basic
credentials, answers ``/`` with its source table, and has a mountpoint that drops the connection
in the middle of a frame.
"""

from __future__ import annotations

import asyncio
import base64
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from pyubx2 import ERR_IGNORE, RTCM3_PROTOCOL, VALCKSUM, UBXReader

RTCM_LOG = "gnss/pygnssutils-testdata/pygpsdata-rtcm3.log"
USERNAME = "inspector-caster-user"
PASSWORD = "s3cret-Caster-Pa55"
MOUNTPOINT = "CAMPATA0"
DROP_MOUNTPOINT = "DROPS"
DROP_AFTER_FRAMES = 25
CHUNK_BYTES = 700

SOURCETABLE = (
    f"STR;{MOUNTPOINT};Test base;RTCM 3.3;1005(10),1077(1),1087(1),1097(1),1127(1),1230(10);2;GPS+GLO+GAL+BDS;"
    "CAMPATA;ISR;32.07;34.77;0;0;u-blox ZED-F9P;none;B;N;9600;real base station log\r\n"
    f"STR;{DROP_MOUNTPOINT};Flaky base;RTCM 3.3;1005(10);2;GPS;CAMPATA;ISR;32.07;34.77;0;0;test;none;B;N;9600;\r\n"
    "CAS;127.0.0.1;2101;Campata test caster;Campata;0;ITA;40.85;14.27;;0;\r\n"
    "NET;CAMPATA;Campata;B;N;;;;\r\n"
    "ENDSOURCETABLE\r\n"
)


def read_rtcm_frames(path: Path) -> list[bytes]:
    """The RTCM 3 frames of a mixed UBX/NMEA/RTCM log, as pyubx2/pyrtcm frame them."""
    with path.open("rb") as stream:
        reader = UBXReader(stream, protfilter=RTCM3_PROTOCOL, validate=VALCKSUM, quitonerror=ERR_IGNORE)
        return [raw for raw, message in reader if message is not None]


@dataclass
class CasterRequest:
    request_line: str
    headers: dict[str, str]


@dataclass
class LocalCaster:
    frames: list[bytes]
    host: str = "127.0.0.1"
    port: int = 0
    requests: list[CasterRequest] = field(default_factory=list)
    gga_lines: list[str] = field(default_factory=list)
    username: str = USERNAME
    password: str = PASSWORD
    mountpoint: str = MOUNTPOINT
    drop_mountpoint: str = DROP_MOUNTPOINT
    drop_after_frames: int = DROP_AFTER_FRAMES
    _loop: asyncio.AbstractEventLoop | None = None
    _server: asyncio.AbstractServer | None = None
    _thread: threading.Thread | None = None

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    @property
    def stream_bytes(self) -> bytes:
        return b"".join(self.frames)

    def start(self) -> None:
        ready = threading.Event()

        def run() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            self._server = loop.run_until_complete(asyncio.start_server(self._handle, self.host, 0))
            self.port = self._server.sockets[0].getsockname()[1]
            ready.set()
            loop.run_forever()
            self._server.close()
            loop.run_until_complete(self._server.wait_closed())
            loop.close()

        self._thread = threading.Thread(target=run, name="local-ntrip-caster", daemon=True)
        self._thread.start()
        if not ready.wait(10):
            raise RuntimeError("the local caster did not start")

    def stop(self) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._loop.stop)
        if self._thread is not None:
            self._thread.join(10)

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            await self._serve(reader, writer)
        except (ConnectionError, asyncio.IncompleteReadError):
            pass
        finally:
            writer.close()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        request_line = (await reader.readline()).decode("latin-1").strip()
        headers: dict[str, str] = {}
        while (line := await reader.readline()) not in (b"\r\n", b"\n", b""):
            name, _, value = line.decode("latin-1").partition(":")
            headers[name.strip().lower()] = value.strip()
        self.requests.append(CasterRequest(request_line, headers))
        if "ntrip-gga" in headers:
            self.gga_lines.append(headers["ntrip-gga"])
        v2 = headers.get("ntrip-version", "").lower() == "ntrip/2.0"
        path = request_line.split(" ")[1] if " " in request_line else "/"
        mountpoint = path.lstrip("/")
        http = "HTTP/1.1" if v2 else "HTTP/1.0"

        if mountpoint == "":
            body = SOURCETABLE.encode()
            if v2:
                writer.write(f"{http} 200 OK\r\nNtrip-Version: Ntrip/2.0\r\nContent-Type: gnss/sourcetable\r\n"
                             f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n".encode() + body)
            else:
                writer.write(f"SOURCETABLE 200 OK\r\nServer: Campata test caster\r\nContent-Type: text/plain\r\n"
                             f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
            await writer.drain()
            return
        if mountpoint not in (MOUNTPOINT, DROP_MOUNTPOINT):
            if v2:
                writer.write(f"{http} 404 Not Found\r\nNtrip-Version: Ntrip/2.0\r\n\r\n".encode())
            else:  # NTRIP 1.0 casters answer an unknown mountpoint with their source table
                writer.write(b"SOURCETABLE 200 OK\r\n\r\n" + SOURCETABLE.encode())
            await writer.drain()
            return
        expected = "Basic " + base64.b64encode(f"{USERNAME}:{PASSWORD}".encode()).decode()
        if headers.get("authorization") != expected:
            writer.write(f'{http} 401 Unauthorized\r\nWWW-Authenticate: Basic realm="{mountpoint}"\r\n\r\n'.encode())
            await writer.drain()
            return

        if mountpoint == DROP_MOUNTPOINT:
            kept = self.frames[:DROP_AFTER_FRAMES]
            payload = b"".join(kept) + self.frames[DROP_AFTER_FRAMES][:10]  # cut inside the next frame
        else:
            payload = self.stream_bytes
        if v2:
            writer.write(f"{http} 200 OK\r\nNtrip-Version: Ntrip/2.0\r\nContent-Type: gnss/data\r\n"
                         "Transfer-Encoding: chunked\r\nCache-Control: no-store\r\n\r\n".encode())
            for i in range(0, len(payload), CHUNK_BYTES):
                chunk = payload[i:i + CHUNK_BYTES]
                writer.write(f"{len(chunk):X}\r\n".encode() + chunk + b"\r\n")
        else:
            writer.write(b"ICY 200 OK\r\n")
            writer.write(payload)
        await writer.drain()
        if mountpoint == DROP_MOUNTPOINT:
            writer.transport.abort()
            return
        # Keep the stream open like a live caster; read GGA lines until the client goes away.
        while line := await reader.readline():
            text = line.decode("latin-1").strip()
            if text.startswith("$"):
                self.gga_lines.append(text)


@pytest.fixture(scope="session")
def rtcm_frames(shared_data: Path) -> list[bytes]:
    frames = read_rtcm_frames(shared_data / RTCM_LOG)
    assert len(frames) > 100
    return frames


@pytest.fixture
def caster(rtcm_frames: list[bytes]) -> Iterator[LocalCaster]:
    server = LocalCaster(rtcm_frames)
    server.start()
    yield server
    server.stop()
