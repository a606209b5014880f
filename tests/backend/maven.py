"""Java programs for the tests, from Maven Central: the classpath of a small POM, resolved once.

A POM under the test tree names the artifacts (Jena's command-line tools, Fuseki); Maven resolves
them into ~/.m2 the first time, and the classpath is kept in ~/.cache/campata under the POM's
content hash, since Maven's own start takes longer than most of the tests that use it. Java and
Maven come from infra/scripts/install-system-deps.sh (which `make test` runs).
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

CACHE_DIR = Path.home() / ".cache" / "campata"
RESOLVE_TIMEOUT_S = 600


class JavaMissing(RuntimeError):
    """``java`` or ``mvn`` is not on PATH."""


def require_java() -> None:
    missing = [tool for tool in ("java", "mvn") if shutil.which(tool) is None]
    if missing:
        raise JavaMissing(
            f"{' and '.join(missing)} not found on PATH: Java 17 and Maven come with "
            "infra/scripts/install-system-deps.sh (run by `make test`)"
        )


def maven_classpath(pom: Path, cache_name: str) -> str:
    """The classpath of ``pom``'s dependencies, jars in ~/.m2; resolved by Maven when the cached
    one (``~/.cache/campata/<cache_name>``) is for another version of the POM or names a jar gone."""
    require_java()
    cache = CACHE_DIR / cache_name
    key = hashlib.sha256(Path(pom).read_bytes()).hexdigest()
    if cache.exists():
        cached_key, _, classpath = cache.read_text().strip().partition("\n")
        if cached_key == key and classpath and all(Path(jar).is_file() for jar in classpath.split(":")):
            return classpath
    out = cache.with_suffix(".new")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mvn", "-q", "-B", "-f", str(pom), "dependency:build-classpath", f"-Dmdep.outputFile={out}"],
        capture_output=True, text=True, timeout=RESOLVE_TIMEOUT_S,
    )
    if done.returncode != 0:
        raise RuntimeError(f"Maven could not resolve {pom}: {done.stdout[-2000:]}{done.stderr[-2000:]}")
    classpath = out.read_text().strip()
    out.write_text(f"{key}\n{classpath}")
    out.replace(cache)
    return classpath
