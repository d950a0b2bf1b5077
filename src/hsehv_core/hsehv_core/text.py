"""The one-line form of an error's message (for exit-2 command lines, node replies and logs)."""

from __future__ import annotations


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (white space runs collapsed); its type name if empty."""
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__
