"""Shared state of one reproduction run: output folder, mode, progress, written files, claims."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import atomic_write_text
from ..errors import SimulationDiverged

__all__ = ["Claim", "Section", "Context", "CachedRuns"]


@dataclass
class Claim:
    """One conclusion of the paper and the verdict this run's evidence gives.

    Attributes
    ----------
    key : str
        Short identifier, e.g. ``"nspim_lower_bound"``.
    statement : str
        The paper's claim, in one sentence.
    verdict : str
        ``"holds"``, ``"does not hold"``, ``"partly holds"`` or ``"not checked"``.
    evidence : str
        What was computed in this run that decides it (markdown).
    """

    key: str
    statement: str
    verdict: str
    evidence: str


@dataclass
class Section:
    """One part of the report (a table or a figure of the paper, or a group of them)."""

    key: str
    title: str
    markdown: str
    figures: list[Path] = field(default_factory=list)


@dataclass
class Context:
    """Where a reproduction writes, how thorough it is, and what it has produced so far."""

    out: Path
    quick: bool = False
    verbose: bool = True
    sections: list[Section] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    #: intermediate results one item hands to another (e.g. Tables 4–5 to the claims)
    store: dict = field(default_factory=dict)
    started: float = field(default_factory=time.perf_counter)

    def progress(self, message: str) -> None:
        """Print a progress line with the elapsed time (stderr)."""
        if self.verbose:
            print(f"[{time.perf_counter() - self.started:7.1f} s] {message}", file=sys.stderr, flush=True)

    def path(self, name: str) -> Path:
        """Path of an output file inside the output folder (recorded as written by the caller)."""
        p = self.out / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write_text(self, name: str, text: str) -> Path:
        """Write a text file atomically into the output folder and record it."""
        p = atomic_write_text(self.path(name), text)
        self.files.append(p)
        return p

    def record(self, path: Path) -> Path:
        """Record a file written by someone else (a plot)."""
        self.files.append(Path(path))
        return Path(path)


class CachedRuns:
    """Simulation runs computed once and shared by the figures, tables and claims of a reproduction."""

    def __init__(self):
        self.cache: dict = {}

    def cached(self, key, simulate):
        """(history, divergence message or None) of ``simulate()``, computed on the first request for `key`."""
        if key not in self.cache:
            try:
                self.cache[key] = (simulate(), None)
            except SimulationDiverged as exc:
                self.cache[key] = (exc.partial, str(exc))
        return self.cache[key]

    @staticmethod
    def paper_methods():
        """(method, size) at the paper's settings, for every registered method the paper uses."""
        from .. import paper
        from ..discretizations import available_methods

        return [(m, paper.PAPER_METHODS[m]) for m in paper.PAPER_METHODS if m in available_methods()]
