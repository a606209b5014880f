"""Streaming N-Triples output (W3C RDF 1.1 N-Triples) for the IFC-to-graph conversion.

Terms are formatted as strings once and written in large chunks; nothing is kept in memory but
the current chunk. The writer is all-or-nothing: it writes to a hidden partial file beside the
target and renames it into place only on :meth:`NTriplesWriter.commit`; leaving the ``with`` block
without committing (an exception) removes the partial file.

>>> iri("urn:campata:model:a b")
'<urn:campata:model:a\\\\u0020b>'
>>> literal('say "hi"\\n')
'"say \\\\"hi\\\\"\\\\n"'
>>> literal(1.5, XSD_DOUBLE)
'"1.5"^^<http://www.w3.org/2001/XMLSchema#double>'
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from types import TracebackType

from campata.ifc.errors import ValueTooLargeError
from campata.vocab import XSD

XSD_STRING = XSD + "string"
XSD_DOUBLE = XSD + "double"
XSD_INTEGER = XSD + "integer"
XSD_BOOLEAN = XSD + "boolean"
XSD_DATETIME = XSD + "dateTime"

# N-Triples grammar [18] IRIREF excludes these characters; they are written as UCHAR escapes.
_IRI_FORBIDDEN = {c: f"\\u{ord(c):04X}" for c in '<>"{}|^`\\ '}
_IRI_FORBIDDEN.update({chr(i): f"\\u{i:04X}" for i in range(0x21)})
_IRI_TABLE = str.maketrans(_IRI_FORBIDDEN)
# Grammar [9] STRING_LITERAL_QUOTE: ", \, LF and CR must be escaped (ECHAR).
_LIT_TABLE = str.maketrans({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r"})


MAX_STATEMENT_BYTES = 16 * 1024 * 1024
"""The longest statement the graph store's N-Triples parser reads, in UTF-8 bytes from the start of
the subject to the end of the object: Oxigraph's lexer keeps a statement's terms in one buffer of
16 MiB (pyoxigraph 0.5 ``bulk_load`` and ``oxigraph serve`` alike: "Reached the buffer maximal size
of 16777216"). A longer one would fail the whole load, so the writer refuses it with its name."""
_CHARS_SURELY_SHORT = MAX_STATEMENT_BYTES // 4 - 2
"""Statements of at most this many characters are shorter than the limit (UTF-8 takes at most 4
bytes a character): only longer ones are encoded to be measured."""

_IRI_NEEDS_ESCAPE = re.compile(r'[\x00-\x20<>"{}|^`\\]').search
_LIT_NEEDS_ESCAPE = re.compile(r'[\\"\n\r]').search


def iri(value: str) -> str:
    """An IRI term ``<...>`` with the characters N-Triples forbids escaped."""
    if _IRI_NEEDS_ESCAPE(value):
        value = value.translate(_IRI_TABLE)
    return "<" + value + ">"


def _double_lexical(value: float) -> str:
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


def literal(value: object, datatype: str | None = None) -> str:
    """A literal term; the datatype defaults from the Python type (str, bool, int, float)."""
    if datatype is None:
        if isinstance(value, bool):
            datatype = XSD_BOOLEAN
        elif isinstance(value, int):
            datatype = XSD_INTEGER
        elif isinstance(value, float):
            datatype = XSD_DOUBLE
        else:
            datatype = XSD_STRING
    if datatype == XSD_BOOLEAN:
        lexical = "true" if value else "false"
    elif datatype == XSD_DOUBLE:
        # A string is taken as an already formatted lexical form (e.g. fixed 6 decimals).
        lexical = value if isinstance(value, str) else _double_lexical(float(value))  # type: ignore[arg-type]
    elif datatype == XSD_INTEGER:
        lexical = str(int(value))  # type: ignore[call-overload]
    else:
        lexical = str(value)
    if _LIT_NEEDS_ESCAPE(lexical):
        lexical = lexical.translate(_LIT_TABLE)
    text = '"' + lexical + '"'
    if datatype == XSD_STRING:
        return text
    return text + "^^<" + datatype + ">"


def _check_statement_size(s: str, p: str, o: str) -> None:
    size = len(f"{s} {p} {o}".encode())
    if size > MAX_STATEMENT_BYTES:
        mib = 1024 * 1024
        raise ValueTooLargeError(
            f"a value of {size / mib:.1f} MiB ({p} of {s[:200]}) is larger than the {MAX_STATEMENT_BYTES // mib} MiB"
            " the graph store reads as one statement; shorten or remove that value (a long text, an embedded"
            " image) and upload the model again")


class NTriplesWriter:
    """Writes triples to ``path`` through a partial file renamed into place on commit."""

    CHUNK_LINES = 20_000

    def __init__(self, path: Path):
        self.path = Path(path)
        self.partial_path = self.path.with_name("." + self.path.name + ".partial")
        self.count = 0
        self._buf: list[str] = []
        self._fh = open(self.partial_path, "w", encoding="utf-8", newline="\n")
        self._committed = False

    def add(self, s: str, p: str, o: str) -> None:
        """One triple of already formatted terms; raises ValueTooLargeError for a statement longer
        than the graph store reads (:data:`MAX_STATEMENT_BYTES`)."""
        if len(s) + len(p) + len(o) > _CHARS_SURELY_SHORT:
            _check_statement_size(s, p, o)
        self._buf.append(f"{s} {p} {o} .\n")
        if len(self._buf) >= self.CHUNK_LINES:
            self._flush()

    def _flush(self) -> None:
        self.count += len(self._buf)
        self._fh.write("".join(self._buf))
        self._buf.clear()

    def commit(self) -> Path:
        """Flush, close and move the file into place; returns its final path."""
        self._flush()
        self._fh.close()
        os.replace(self.partial_path, self.path)
        self._committed = True
        return self.path

    def abort(self) -> None:
        """Close and remove the partial file (a no-op after commit)."""
        if self._committed:
            return
        self._buf.clear()
        if not self._fh.closed:
            self._fh.close()
        try:
            self.partial_path.unlink()
        except FileNotFoundError:
            pass

    def __enter__(self) -> NTriplesWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self._committed:
            self.abort()
