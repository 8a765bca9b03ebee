"""The licence of a model from its package's Debian machine-readable copyright file (DEP-5).

Stanzas are blank-line separated; a `Files:` stanza lists glob patterns and a `License:` whose
first line is the short name. A model takes the first stanza with a pattern matching one of its
keys (e.g. "KatorLegaz/x" for a Sweet Home 3D library), else the `Files: *` stanza.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path


def parse_copyright(text: str) -> list[tuple[list[str], str, str]]:
    """(patterns, licence short name, copyright holders) of every Files stanza, in file order."""
    out = []
    for block in text.split("\n\n"):
        fields: dict[str, str] = {}
        current = None
        for line in block.splitlines():
            if line[:1] in (" ", "\t") and current:
                fields[current] += "\n" + line.strip()
            elif ":" in line:
                current, _, value = line.partition(":")
                current = current.strip()
                fields[current] = value.strip()
        if "Files" in fields and "License" in fields:
            patterns = fields["Files"].split()
            holders = " ".join(fields.get("Copyright", "").split())
            out.append((patterns, fields["License"].splitlines()[0].strip(), holders))
    return out


def licence_for(copyright_file: Path, keys: list[str]) -> tuple[str, str]:
    """(licence, copyright holders) for the first key a Files stanza matches; ('unknown', '') without a file."""
    if not copyright_file.is_file():
        return "unknown", ""
    stanzas = parse_copyright(copyright_file.read_text(errors="replace"))
    for key in keys:
        for patterns, licence, holders in stanzas:
            if any(p != "*" and fnmatch.fnmatch(key.lower(), p.lower()) for p in patterns):
                return licence, holders
    for patterns, licence, holders in stanzas:
        if "*" in patterns:
            return licence, holders
    return "unknown", ""
