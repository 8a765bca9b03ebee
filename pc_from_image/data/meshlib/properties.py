"""Java .properties files, as Sweet Home 3D writes its furniture catalogs.

Only what the catalogs use: `key=value` / `key:value` / `key value` lines, `#` and `!` comments,
a trailing backslash continuing a line, `\\uXXXX` and the usual backslash escapes. The file is
ISO-8859-1 (the Java default for .properties), which never fails to decode.
"""

from __future__ import annotations

import re

_ESCAPES = {"t": "\t", "n": "\n", "r": "\r", "f": "\f"}
_SEPARATOR = re.compile(r"(?<!\\)[=:]|(?<!\\)\s")


def _unescape(text: str) -> str:
    out = []
    i = 0
    while i < len(text):
        ch = text[i]
        if ch != "\\" or i + 1 == len(text):
            out.append(ch)
            i += 1
            continue
        nxt = text[i + 1]
        if nxt == "u" and re.fullmatch(r"[0-9a-fA-F]{4}", text[i + 2 : i + 6] or ""):
            out.append(chr(int(text[i + 2 : i + 6], 16)))
            i += 6
        else:
            out.append(_ESCAPES.get(nxt, nxt))
            i += 2
    return "".join(out)


def _logical_lines(text: str) -> list[str]:
    """Physical lines joined where one ends in an odd number of backslashes (continuation)."""
    lines: list[str] = []
    pending = ""
    for raw in text.splitlines():
        line = raw.lstrip() if pending else raw
        if not pending and (not line.strip() or line.lstrip()[:1] in ("#", "!")):
            continue
        trailing = len(line) - len(line.rstrip("\\"))
        if trailing % 2 == 1:
            pending += line[:-1]
            continue
        lines.append(pending + line)
        pending = ""
    if pending:
        lines.append(pending)
    return lines


def parse_properties(data: bytes) -> dict[str, str]:
    """Keys and values of a .properties file (later keys win, as in java.util.Properties)."""
    out: dict[str, str] = {}
    for line in _logical_lines(data.decode("latin-1")):
        line = line.lstrip()
        m = _SEPARATOR.search(line)
        if m is None:
            out[_unescape(line)] = ""
            continue
        key = line[: m.start()]
        rest = line[m.end() :].lstrip()
        if m.group().isspace() and rest[:1] in ("=", ":"):
            rest = rest[1:].lstrip()
        out[_unescape(key)] = _unescape(rest)
    return out


def indexed_entries(props: dict[str, str]) -> dict[int, dict[str, str]]:
    """Group `name#3=...` style keys by their index: {3: {"name": ..., "model": ...}}."""
    out: dict[int, dict[str, str]] = {}
    for key, value in props.items():
        field, sep, index = key.rpartition("#")
        if sep and index.isdigit():
            out.setdefault(int(index), {})[field] = value
    return dict(sorted(out.items()))
