"""Test levels and shared data.

tests/unit: one module or function, no pipeline run (seconds). tests/integration: components
together, the CLI, files in and out, short pipeline runs. tests/acceptance: accuracy of whole
runs against ground truth. Each test gets its level's marker (`pytest -m unit`).

Tests that read ../shared/data (the public recordings beside the checkout) skip with a message
where it is absent; a test reads it when its code, or a fixture it uses, names a module-level
path under it.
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


def _source(func) -> str:
    try:
        return inspect.getsource(func)
    except (OSError, TypeError):
        return ""


def _with_helpers(source: str, module, depth: int = 3) -> str:
    """source plus the module's own functions it calls (load_scan() reading KITTI), a few deep."""
    helpers = {
        name: f
        for name, f in vars(module).items()
        if inspect.isfunction(f) and f.__module__ == module.__name__
    }
    seen: set[str] = set()
    for _ in range(depth):
        called = [n for n in helpers if n not in seen and n in source]
        if not called:
            break
        seen.update(called)
        source += "".join(_source(helpers[n]) for n in called)
    return source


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
        source = _source(item.function)
        # ... and the fixtures it uses (a module fixture that loads the data).
        for defs in getattr(item, "_fixtureinfo", None).name2fixturedefs.values():
            source += "".join(_source(d.func) for d in defs)
        source = _with_helpers(source, module)
        used = [name for name in missing if name in source]
        if used:
            path = missing[used[0]]
            item.add_marker(pytest.mark.skip(reason=f"needs {path} (shared data absent here)"))
