"""Test levels and shared data.

tests/unit: one module or function, no pipeline run (seconds). tests/integration: components
together, the CLI, files in and out, short pipeline runs. tests/acceptance: accuracy of whole
runs against ground truth. Each test gets its level's marker (`pytest -m unit`).

Tests that read ../shared/data (the public recordings beside the checkout) skip with a message
where it is absent; a test reads it when its code names a module-level path under it.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = (ROOT / ".." / "shared" / "data").resolve()
LEVELS = ("unit", "integration", "acceptance")


def _missing_data_paths(module) -> dict[str, Path]:
    """Module-level Paths under ../shared/data that do not exist, by name."""
    out = {}
    for name, value in vars(module).items():
        if isinstance(value, Path):
            try:
                inside = value.resolve().is_relative_to(SHARED_DATA)
            except OSError:
                continue
            if inside and not value.exists():
                out[name] = value
    return out


def pytest_collection_modifyitems(config, items):
    missing_by_module: dict[str, dict[str, Path]] = {}
    for item in items:
        level = Path(item.fspath).parent.name
        if level in LEVELS:
            item.add_marker(getattr(pytest.mark, level))
        module = item.module
        if module.__name__ not in missing_by_module:
            missing_by_module[module.__name__] = _missing_data_paths(module)
        missing = missing_by_module[module.__name__]
        if not missing:
            continue
        try:
            source = inspect.getsource(item.function)
        except (OSError, TypeError):
            continue
        used = [name for name in missing if name in source]
        if used:
            path = missing[used[0]]
            item.add_marker(pytest.mark.skip(reason=f"needs {path} (shared data absent here)"))
