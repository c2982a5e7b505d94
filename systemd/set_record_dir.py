#!/usr/bin/env python3
"""Set ``record.dir`` in a gateway config (TOML) and change nothing else; ``install.sh`` uses it.

Python's ``tomllib`` reads TOML but cannot write it, and a rewrite through a TOML writer (tomlkit)
would be a dependency of the installer for one key: instead the one line that sets the key is
replaced (or added) and the result is read back. The file is replaced, atomically, only if it
still parses, ``record.dir`` has the new value and every other key its old one; otherwise nothing
is written and the message says to set the key by hand. Standard library only (Python >= 3.11).

Usage: ``set_record_dir.py CONFIG DIR``. Exit 0 done, 1 not done (why on stderr), 2 bad usage.
"""

from __future__ import annotations

import copy
import json
import os
import re
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

#: A table header ``[name]`` (not ``[[name]]``), with an optional comment.
_HEADER = re.compile(r"^\s*\[(?!\[)\s*([^\]\[]+?)\s*\]\s*(#.*)?$")
_ARRAY_HEADER = re.compile(r"^\s*\[\[")
_DIR_KEY = re.compile(r"^\s*(dir|\"dir\"|'dir')\s*=")
_DOTTED_KEY = re.compile(r"^\s*record\s*\.\s*dir\s*=")
_INLINE_TABLE = re.compile(r"^\s*record\s*=")


def _table_name(raw: str) -> str:
    return ".".join(part.strip().strip("\"'") for part in raw.split("."))


def edit(text: str, value: str) -> str:
    """``text`` with ``record.dir`` set to ``value``; raises ValueError when that cannot be done
    safely (the caller then leaves the file alone).

    Parameters
    ----------
    text : str
        A TOML document.
    value : str
        The new ``record.dir``.
    """
    try:
        before = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"not valid TOML: {e}") from None
    line = f"dir = {json.dumps(value)}\n"  # a JSON string is a valid TOML basic string
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    table = ""  # the table the current line is in ("" = the root)
    header_at: int | None = None
    done = False
    in_string = ""  # the delimiter of the multi-line string a line is inside, if any
    for i, ln in enumerate(lines):
        if in_string:
            if ln.count(in_string) % 2 == 1:
                in_string = ""
            continue
        for delim in ('"""', "'''"):
            if ln.count(delim) % 2 == 1:
                in_string = delim  # the key on this line opens it; its lines are not keys
        m = _HEADER.match(ln)
        if m:
            table = _table_name(m.group(1))
            if table == "record":
                header_at = i
            continue
        if _ARRAY_HEADER.match(ln):
            table = "[[array]]"
            continue
        if table == "record" and _DIR_KEY.match(ln):
            lines[i] = line
            done = True
            break
        if table == "" and _DOTTED_KEY.match(ln):
            lines[i] = f"record.{line}"
            done = True
            break
        if table == "" and _INLINE_TABLE.match(ln):
            raise ValueError("record is an inline table")
    if not done:
        if header_at is not None:
            lines.insert(header_at + 1, line)
        else:
            lines.append(f"\n[record]\n{line}")
    out = "".join(lines)
    # the proof: everything else as it was, record.dir the new value
    want: dict[str, Any] = copy.deepcopy(before)
    rec = want.setdefault("record", {})
    if not isinstance(rec, dict):
        raise ValueError("record is not a table")
    rec["dir"] = value
    try:
        after = tomllib.loads(out)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"the edit would not parse ({e})") from None
    if after != want:
        raise ValueError("the edit would change more than record.dir")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: set_record_dir.py CONFIG DIR", file=sys.stderr)
        return 2
    path, value = Path(argv[0]), argv[1]
    try:
        text = path.read_text(encoding="utf-8")
        out = edit(text, value)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        print(f"{path}: cannot set record.dir ({e}); set record.dir = {json.dumps(value)} "
              "by hand", file=sys.stderr)
        return 1
    if out == text:
        return 0
    # written beside it and renamed: an interrupted install leaves the old file or the new one
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(out)
        os.chmod(tmp, path.stat().st_mode & 0o7777)
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        print(f"{path}: cannot write ({e})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
