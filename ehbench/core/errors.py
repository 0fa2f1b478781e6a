"""One base for every error that is the user's input or environment, not a bug.

The command line catches :class:`EhbenchError` once and prints its message on one line
(``ehbench: error: <message>``) with exit code 2; the message names what is wrong (a key
path, a file, a value) and what was expected. Each stage keeps its own subclass (SpecError,
ResultsError, BaselineError, ...) so that a library caller can tell them apart.
"""

from __future__ import annotations


class EhbenchError(Exception):
    """An input or environment error with a one-line message; the CLI exits with
    :attr:`exit_code` on it."""

    exit_code: int = 2
