"""Typed, named checks of TOML tables: the one way config and scenario files report mistakes.

Every failure is a :class:`~gateway.errors.ConfigError` naming the file, the dotted key and the
reason; unknown keys are errors with a "did you mean" hint (a key cut short, as "speed" for
"speed_m_s", or a close misspelling). :func:`loads` reads the TOML itself (a file nested too deeply
for the parser, or an integer too long to convert, is a config error too); :class:`Bound` is a
number's physical range with its unit, said in the message.
"""

from __future__ import annotations

import difflib
import math
import re
import reprlib
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from gateway.errors import ConfigError

#: Marks a key without a default in :meth:`Checker.get`.
REQUIRED = object()

_KIND_NAMES: dict[type, str] = {str: "a string", int: "an integer", float: "a number",
                                bool: "a boolean", list: "an array", dict: "a table"}


#: Values quoted in messages are cut short: a message stays one readable line whatever was written.
_SHORT = reprlib.Repr()
_SHORT.maxstring = 60
_SHORT.maxother = 60
_SHORT.maxlist = 6
_SHORT.maxlevel = 3

#: C0 control characters and DEL: no name, path, address or URL in a config needs one, and
#: printed back (check-config, logs) they would garble or drive the terminal.
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def join(where: str, key: str) -> str:
    """The dotted key ``where.key`` (``key`` at the top level)."""
    return f"{where}.{key}" if where else key


def type_name(v: object) -> str:
    return _KIND_NAMES.get(type(v), type(v).__name__)


def positive(v: float) -> str | None:
    return None if v > 0 else "must be greater than 0"


def non_negative(v: float) -> str | None:
    return None if v >= 0 else "must be 0 or more"


def short(v: object) -> str:
    """``repr(v)`` cut to a few dozen characters (for messages)."""
    return _SHORT.repr(v)


def number(x: float) -> str:
    """A bound or a value as a person writes it: ``10``, ``0.01``, ``1e+10``."""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x) if abs(x) < 10**20 else f"about 1e{len(str(abs(x))) - 1}"
    if isinstance(x, float) and x.is_integer() and abs(x) <= 1e7:  # 1000000 for a bound, not 1e+06
        return str(int(x))
    short_form = f"{x:g}"
    # a value a hair outside a bound must not read as the bound itself ("got 2" for 2 - 1e-16)
    return short_form if float(short_form) == x else repr(x)


@dataclass(frozen=True, slots=True)
class Bound:
    """The physical range of one number, as a ``check`` for :meth:`Checker.get`.

    Parameters
    ----------
    lo, hi : float
        The range, both ends included unless ``lo_open``.
    unit : str
        Said after the range in the message ("s", "m", "MB" ...); "" for a pure number.
    lo_open : bool
        ``lo`` itself excluded ("greater than 0").
    """

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False

    def __contains__(self, v: float) -> bool:
        return (v > self.lo if self.lo_open else v >= self.lo) and v <= self.hi

    def describe(self) -> str:
        """``between 0 and 10 s``, ``greater than 0 and at most 3600 s``."""
        u = f" {self.unit}" if self.unit else ""
        if self.lo_open:
            return f"greater than {number(self.lo)} and at most {number(self.hi)}{u}"
        return f"between {number(self.lo)} and {number(self.hi)}{u}"

    def __call__(self, v: float) -> str | None:
        return None if v in self else f"must be {self.describe()} (got {number(v)})"


def loads(c: Checker, text: str) -> dict[str, Any]:
    """Parse TOML ``text``; every way it can fail is a :class:`ConfigError` of the whole file.

    tomllib raises RecursionError on arrays or inline tables nested some hundreds deep, and
    ValueError (not its TOMLDecodeError) on an integer of more than 4300 digits: both are a bad
    file, not a crash.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise c.fail("", f"not valid TOML: {e}") from None
    except RecursionError:
        raise c.fail("", "not valid TOML: arrays or tables nested too deeply") from None
    except ValueError as e:
        raise c.fail("", f"not valid TOML: {e}") from None


class Checker:
    """Checks the tables of one file; ``fail`` builds the error with the file's name.

    A string value never holds a NUL (no path, name or URL can); with ``plain_text`` it holds no
    control character at all.
    """

    def __init__(self, file: str, *, plain_text: bool = False) -> None:
        self.file = file
        self.plain_text = plain_text

    def fail(self, key: str, reason: str) -> ConfigError:
        return ConfigError(self.file, key, reason)

    def table(self, raw: object, where: str) -> dict[str, Any]:
        if not isinstance(raw, dict):
            raise self.fail(where, f"must be a table, got {type_name(raw)}")
        return raw

    def tables(self, raw: object, where: str) -> list[dict[str, Any]]:
        if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
            raise self.fail(where, f"must be an array of tables ([[{where}]])")
        return raw

    def unknown(self, raw: Mapping[str, object], where: str, allowed: set[str]) -> None:
        for k in raw:
            if k not in allowed:
                # a key cut short ("speed" for "speed_m_s", "baud" for "baudrate") first
                m = [a for a in sorted(allowed) if len(k) >= 4 and a.startswith(k)][:1] or \
                    difflib.get_close_matches(k, sorted(allowed), n=1, cutoff=0.75)
                more = f" (did you mean '{m[0]}'?)" if m else ""
                raise self.fail(join(where, k),
                                f"unknown key{more}; allowed here: {', '.join(sorted(allowed))}")

    def get(self, raw: Mapping[str, object], where: str, key: str, kind: type | tuple[type, ...],
            default: object = REQUIRED, check: Callable[[Any], str | None] | None = None) -> Any:
        """The value of ``key``, of type ``kind`` (an integer is accepted for a float), passing
        ``check`` (which returns a reason, or None); ``default`` when absent."""
        full = join(where, key)
        if key not in raw:
            if default is REQUIRED:
                raise self.fail(full, "missing (required)")
            return default
        v = raw[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        # TOML integers are acceptable where a float is asked for; booleans are never numbers.
        if float in kinds and isinstance(v, int) and not isinstance(v, bool):
            try:
                v = float(v)
            except OverflowError:  # a TOML integer has no size limit
                raise self.fail(full, f"{number(v)} is out of range") from None
        want = " or ".join(_KIND_NAMES.get(k, k.__name__) for k in kinds)
        if isinstance(v, bool) and bool not in kinds:
            raise self.fail(full, f"must be {want}, got a boolean")
        if not isinstance(v, kinds):
            raise self.fail(full, f"must be {want}, got {type_name(v)} {short(v)}")
        if isinstance(v, float) and not math.isfinite(v):
            raise self.fail(full, "must be a finite number")
        if isinstance(v, str):
            m = _CONTROL.search(v) if self.plain_text else None
            ch = "\x00" if "\x00" in v else (m.group() if m else "")
            if ch:
                raise self.fail(full, f"must not contain control characters (found {ch!r})")
        if check is not None:
            msg = check(v)
            if msg:
                raise self.fail(full, msg)
        return v
