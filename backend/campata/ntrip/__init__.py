"""NTRIP client: fetches RTK corrections (RTCM 3) from a caster for the relay to the browser.

Browsers cannot open TCP to a caster, so the platform connects (v1 or v2, mountpoint,
credentials), checks the RTCM 3 framing, and the ``ntrip`` service streams the frames to the page
over a WebSocket (``campata.api.routes.ntrip``), which writes them to the receiver over Bluetooth.
"""

from campata.ntrip.client import (
    Caster,
    Credentials,
    NtripStream,
    fetch_sourcetable,
    open_stream,
    parse_caster,
)
from campata.ntrip.errors import (
    NtripAuthError,
    NtripConnectionError,
    NtripError,
    NtripMountpointError,
    NtripProtocolError,
)
from campata.ntrip.rtcm import Rtcm3Framer, rtcm3_message_type
from campata.ntrip.sourcetable import SourceTable, StreamRecord, parse_sourcetable

__all__ = [
    "Caster",
    "Credentials",
    "NtripAuthError",
    "NtripConnectionError",
    "NtripError",
    "NtripMountpointError",
    "NtripProtocolError",
    "NtripStream",
    "Rtcm3Framer",
    "SourceTable",
    "StreamRecord",
    "fetch_sourcetable",
    "open_stream",
    "parse_caster",
    "parse_sourcetable",
    "rtcm3_message_type",
]
