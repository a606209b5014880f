"""Write a simulated session as a session log (JSON Lines, schema v1)."""

from __future__ import annotations

import os
from pathlib import Path

from campata.sim.session import SimulatedSession


def write_session(session: SimulatedSession, path: str | os.PathLike[str]) -> int:
    """Write ``session`` to ``path`` (atomically: a partial file never replaces an old one).

    Returns the number of lines written.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    n = 0
    with open(tmp, "w", encoding="utf-8") as f:
        for line in session.lines():
            f.write(line)
            f.write("\n")
            n += 1
    os.replace(tmp, path)
    return n
