"""NTRIP relay benchmark: latency the platform's WebSocket relay adds per RTCM 3 message, loopback.

A local caster (campata.ntrip.testing) sends the RTCM 3 frames of a real base-station log one at a
time, 10 ms apart, and notes ``time.perf_counter()`` as it hands each frame to its socket. The
same frames are received (a) directly by the NTRIP client (``open_stream``), (b) through the relay
route ``/api/ntrip/stream`` served by uvicorn, by a ``websockets`` client. Latency per frame =
receive time - send time; the relay's added latency is (b) - (a), by percentile. Caster, relay and
client share one process (three threads), so the figures include the interpreter's own scheduling.

Run: ``.venv/bin/python -m bench.ntrip_relay [--frames N] [--interval-ms MS]``; prints the figures
and writes ``bench/out/ntrip_relay.json``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform as host
import statistics
import tempfile
import time
from pathlib import Path

import websockets

from campata.ntrip import Credentials, open_stream, parse_caster
from campata.ntrip.testing import RTCM_LOG, LocalCaster, LocalRelay, read_rtcm_frames

OUT = Path(__file__).resolve().parent / "out" / "ntrip_relay.json"
ROOT = Path(__file__).resolve().parents[1]


def _percentiles(values_ms: list[float]) -> dict[str, float]:
    ordered = sorted(values_ms)
    q = statistics.quantiles(ordered, n=100)
    return {"median_ms": statistics.median(ordered), "p95_ms": q[94], "p99_ms": q[98], "max_ms": ordered[-1]}


async def _direct(caster: LocalCaster, count: int) -> list[float]:
    received: list[float] = []
    async with open_stream(parse_caster(caster.address), caster.mountpoint,
                           Credentials(caster.username, caster.password), version=2) as stream:
        async for _frame in stream.frames():
            received.append(time.perf_counter())
            if len(received) == count:
                break
    return received


async def _relayed(caster: LocalCaster, relay: LocalRelay, count: int) -> list[float]:
    received: list[float] = []
    async with websockets.connect(relay.url, subprotocols=["campata.ntrip.v1", f"bearer.{relay.token}"],
                                  max_size=None) as ws:
        await ws.send(json.dumps({"caster": caster.address, "mountpoint": caster.mountpoint,
                                  "username": caster.username, "password": caster.password, "version": 2}))
        status = json.loads(await ws.recv())
        assert status["state"] == "streaming", status
        while len(received) < count:
            message = await ws.recv()
            if isinstance(message, bytes):
                received.append(time.perf_counter())
    return received


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--interval-ms", type=float, default=10.0)
    args, _ = parser.parse_known_args()
    shared = Path(os.environ.get("CAMPATA_SHARED_DATA", ROOT.parent / "shared" / "data"))
    frames = read_rtcm_frames(shared / RTCM_LOG)[: args.frames]
    caster = LocalCaster(frames, frame_interval_s=args.interval_ms / 1000)
    caster.start()
    results: dict[str, dict[str, float]] = {}
    latencies: dict[str, list[float]] = {}
    try:
        with tempfile.TemporaryDirectory(prefix="campata-bench-relay-") as tmp:
            relay = LocalRelay(Path(tmp) / "data", casters=caster.address)
            relay.start()
            try:
                for name, run in (("direct", lambda: _direct(caster, len(frames))),
                                  ("relay", lambda: _relayed(caster, relay, len(frames)))):
                    caster.sent_at.clear()
                    received = asyncio.run(run())
                    sent = caster.sent_at[: len(received)]
                    latencies[name] = [(r - s) * 1000 for r, s in zip(received, sent, strict=True)]
                    results[name] = _percentiles(latencies[name])
            finally:
                relay.stop()
    finally:
        caster.stop()
    added = {key: results["relay"][key] - results["direct"][key] for key in ("median_ms", "p95_ms", "p99_ms")}
    report = {
        "benchmark": "ntrip_relay",
        "frames": len(frames),
        "frame_bytes_mean": statistics.mean(map(len, frames)),
        "interval_ms": args.interval_ms,
        "direct": results["direct"],
        "relay": results["relay"],
        "added_by_relay": added,
        "host": {"python": host.python_version(), "machine": host.machine(), "cpus": os.cpu_count()},
    }
    print(f"NTRIP relay latency per RTCM 3 message, loopback ({len(frames)} real frames, "
          f"mean {report['frame_bytes_mean']:.0f} B, every {args.interval_ms:g} ms)")
    print(f"{'path':<8}{'median ms':>11}{'p95 ms':>9}{'p99 ms':>9}{'max ms':>9}")
    for name in ("direct", "relay"):
        r = results[name]
        print(f"{name:<8}{r['median_ms']:>11.3f}{r['p95_ms']:>9.3f}{r['p99_ms']:>9.3f}{r['max_ms']:>9.3f}")
    print(f"added by the relay: median {added['median_ms']:.3f} ms, p95 {added['p95_ms']:.3f} ms, "
          f"p99 {added['p99_ms']:.3f} ms")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(report, indent=2))
    print(f"written {OUT}")


if __name__ == "__main__":
    main()
