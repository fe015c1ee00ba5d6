"""Errors every layer may raise.

``CliError`` is a user's mistake on a command line (a bad argument, a missing file): the command
prints it as one line and exits with status 2, never with a traceback.
"""

from __future__ import annotations

import argparse
import sys


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


# the optional packages of each extra: a command needing one says which extra to install
EXTRA_OF_MODULE = {"cv2": "ground", "torch": "ground", "tqdm": "ground", "onnx": "ground", "onnxruntime": "ground",
                   "sklearn": "ground", "xgboost": "ground", "pycocotools": "ground", "yaml": "ground",
                   "aiomqtt": "ground", "paho": "ground", "matplotlib": "sim"}


def missing_extra(exc: ModuleNotFoundError) -> str | None:
    """The one line for a missing optional package, or None when it is not one of the extras'."""
    top = (exc.name or "").split(".")[0]
    extra = EXTRA_OF_MODULE.get(top)
    if extra is None:
        return None
    return (f"install '.[{extra}]' for this (the '{top}' package is missing): "
            f"pip install -c constraints.txt -e '.[{extra}]'")


def version() -> str:
    try:
        from importlib.metadata import version as dist_version

        return dist_version("panodock")
    except Exception:  # noqa: BLE001 - a source checkout without metadata
        return "0+unknown"


def run_guarded(prog: str, func, *args) -> int:
    """Run a command: a user error, a missing extra or a file error is one line and exit 2, never a
    traceback; anything else is one line, exit 1 (PANODOCK_TRACEBACK=1 shows the traceback)."""
    import os

    try:
        return int(func(*args) or 0)
    except CliError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        line = missing_extra(exc)
        if line is None or os.environ.get("PANODOCK_TRACEBACK"):
            raise
        print(f"{prog}: error: {line}", file=sys.stderr)
        return 2
    except OSError as exc:
        if os.environ.get("PANODOCK_TRACEBACK"):
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # noqa: BLE001 - one line, not a wall of text, for an operator
        if os.environ.get("PANODOCK_TRACEBACK"):
            raise
        print(f"{prog}: internal error: {type(exc).__name__}: {exc} (PANODOCK_TRACEBACK=1 shows where)",
              file=sys.stderr)
        return 1


def bounded(kind, low=None, high=None, what: str = "value"):
    """An argparse ``type`` that accepts ``kind`` within [low, high] and says the range otherwise."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {kind.__name__}") from None
        if kind is float and value != value:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number")
        if (low is not None and value < low) or (high is not None and value > high):
            span = f"[{low}, {high}]" if high is not None else f">= {low}"
            raise argparse.ArgumentTypeError(f"{what} must be in {span}, got {text}")
        return value
    return parse


def needs_module(module: str, extra: str, option: str) -> None:
    """CliError at once (before any work) when ``option`` needs an optional package that is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CliError(f"{option} needs '{module}': install '.[{extra}]' for this "
                       f"(pip install -c constraints.txt -e '.[{extra}]')")


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")
