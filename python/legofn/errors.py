"""Errors a user can cause. The CLI prints them as one line and exits with code 2."""

from __future__ import annotations

import os


class LegofnError(Exception):
    """Base class of every error the CLI reports without a traceback."""


class InputError(LegofnError):
    """A file or folder the user gave cannot be used: names the path and the problem."""

    def __init__(self, path: str | os.PathLike | None, problem: str):
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)
