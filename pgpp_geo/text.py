r"""Text from files and users made safe to print: control characters escaped, length bounded.

A world's name, an obstacle id or an unknown key comes from a file and may hold anything:
a terminal escape sequence, a newline that forges a second report line, or ten megabytes.
Reports and error messages show such text through :func:`shown` (escaped, truncated) or
:func:`printable` (escaped only, for whole messages whose parts are already bounded).

Examples
--------
>>> shown("ok")
'ok'
>>> shown("a\x1b[31mred\nline")
'a\\x1b[31mred\\nline'
>>> shown("x" * 100, limit=10)
'xxxxxxxxxx... (100 characters)'
"""

from __future__ import annotations

__all__ = ["SHOWN_LIMIT", "printable", "shown"]

# Characters of file text shown in one report field or message before it is cut.
SHOWN_LIMIT = 80

_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(ch: str) -> str:
    if ch in _ESCAPES:
        return _ESCAPES[ch]
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def printable(text: str) -> str:
    """``text`` with every character that does not print plainly written as a Python escape.

    Every control, format (bidi overrides...), separator other than the plain space,
    surrogate and unassigned character.
    """
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else _escape(ch) for ch in text)


def shown(text: str, limit: int = SHOWN_LIMIT) -> str:
    """``text`` escaped (:func:`printable`) and cut to ``limit`` characters of the original.

    A cut text says how long it was.
    """
    if len(text) <= limit:
        return printable(text)
    return f"{printable(text[:limit])}... ({len(text):,} characters)"
