"""Outcome values shared by the searches: what a search returns when it finds nothing."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Infeasible:
    """A search that found nothing, and why; returned instead of its result (never raised),
    and false in a boolean test."""

    reason: str

    def __bool__(self) -> bool:
        return False
