"""Argument types for the command line: each rejects bad text with a one-line reason."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def int_in(lo: int, hi: int, unit: str = "") -> Callable[[str], int]:
    """An argument type: an integer in ``[lo, hi]``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo:,}, {hi:,}]{unit}, got {text}")
        return value
    return parse


def float_in(lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    """An argument type: a finite number in ``[lo, hi]``."""
    def parse(text: str) -> float:
        value = finite_float(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo:g}, {hi:g}]{unit}, got {text}")
        return value
    return parse


def output_file(path: Path, what: str) -> Path:
    """``path`` checked before any work: not a folder, in a folder that exists and can be
    written. Raises InvalidInput naming the path."""
    import os

    from optgrasp.errors import InvalidInput

    if path.is_dir():
        raise InvalidInput(f"{what} {str(path)!r} is a folder: give a file path")
    parent = path.parent
    if not parent.is_dir():
        raise InvalidInput(f"{what} {str(path)!r}: the folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise InvalidInput(f"{what} {str(path)!r}: the folder {str(parent)!r} is not writable")
    return path
