"""Functions the isolation tests run in a child process."""

from __future__ import annotations

import os
import time


def square(x: float, progress) -> float:
    for i in range(3):
        progress("counting", i / 2)
    return x * x


def die(progress, **_ignored) -> None:
    progress("geometry", 0.5)
    os._exit(7)  # what an aborting geometry kernel looks like from outside


def refuse(progress, **_ignored) -> None:
    from campata.ifc.errors import IfcParseError

    raise IfcParseError("model.ifc could not be parsed: unexpected token at line 12")


def sleep_forever(progress) -> None:
    while True:
        progress("waiting", 0.0)
        time.sleep(0.05)
