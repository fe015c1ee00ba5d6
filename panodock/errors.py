"""Errors every layer may raise.

``CliError`` is a user's mistake on a command line (a bad argument, a missing file): the command
prints it as one line and exits with status 2, never with a traceback.
"""

from __future__ import annotations


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""
