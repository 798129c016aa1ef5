"""Batch plans: which recordings to run with which variants, read from YAML and checked before
anything runs. Every problem is an InputError naming the plan file and the key, e.g.
`plan.yaml: variants[1].loop: unknown loop method 'ndt' (choose from fn, icp, gicp, none)`.

    recordings:
      - {path: sim/scene1, sensor: rs16, gt: sim/scene1/poses.txt}   # sensor, gt, topic optional
      - {path: "bags/*.bag", topic: /rslidar_points}
      - {path: "sim/demo-seed{seed}", seeds: [0, 1, 2]}              # one recording per seed
    variants:
      - {loop: fn}
      - {name: icp-wide, loop: icp, config: {loop: {search_radius_m: 10}}}
      - {peer: kiss-icp}                                             # legofn.peers
    max_frames: 200    # optional, for every run (a recording's own max_frames wins)
    report: true       # an HTML report per run (default true)

Relative paths are relative to the plan file. A recording's name (its run folders' parent) is
its `name`, else its folder or file name; a variant's is its `name`, else its loop method.
"""

from __future__ import annotations

import glob
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from legofn.errors import InputError

LOOP_METHODS = ("fn", "icp", "gicp", "none")
PLAN_KEYS = ("recordings", "variants", "seeds", "start", "max_frames", "report")
RECORDING_KEYS = ("path", "name", "sensor", "gt", "topic", "format", "seeds", "start", "max_frames")
VARIANT_KEYS = ("name", "loop", "config", "loop_candidates", "dynamic_removal", "peer")
OUR_KEYS = ("loop", "config", "loop_candidates", "dynamic_removal")  # not with a peer
LOOP_CANDIDATES = ("distance", "descriptor", "both")
SEED = "{seed}"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


@dataclass(frozen=True)
class Recording:
    """One recording to run: absolute paths, the seed it was expanded with (or None)."""

    name: str
    path: str
    group: str  # the plan entry's name, shared by its seeds (mean +- std over them)
    seed: int | None = None
    sensor: str | None = None  # None: as `legofn run` without --sensor
    gt: str | None = None
    topic: str | None = None
    format: str | None = None
    start: int = 0
    max_frames: int | None = None


@dataclass(frozen=True)
class Variant:
    name: str
    loop: str = "fn"
    config: dict = field(default_factory=dict)
    loop_candidates: str | None = None
    dynamic_removal: bool = True
    peer: str | None = None  # another system (legofn.peers) instead of our pipeline


@dataclass(frozen=True)
class Plan:
    path: Path
    recordings: list[Recording]
    variants: list[Variant]
    report: bool = True


class _Checker:
    """Builds the one-line errors: the plan file, then the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, problem: str) -> InputError:
        return InputError(self.path, f"{key}: {problem}" if key else problem)

    def mapping(self, value: Any, key: str, known: tuple[str, ...]) -> Mapping:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"must be a mapping, got {_kind(value)}")
        for k in value:
            if k not in known:
                raise self.fail(
                    f"{key}.{k}" if key else str(k), f"unknown key (known: {', '.join(known)})"
                )
        return value

    def text(self, entry: Mapping, key: str, where: str, required: bool = False) -> str | None:
        value = entry.get(key)
        if value is None:
            if required:
                raise self.fail(f"{where}.{key}", "missing")
            return None
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{where}.{key}", f"must be a non-empty string, got {value!r}")
        return value

    def integer(self, entry: Mapping, key: str, where: str, minimum: int) -> int | None:
        value = entry.get(key)
        if value is None:
            return None
        if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
            raise self.fail(f"{where}.{key}", f"must be an integer >= {minimum}, got {value!r}")
        return value

    def seeds(self, entry: Mapping, where: str) -> list[int] | None:
        value = entry.get("seeds")
        if value is None:
            return None
        if not isinstance(value, list) or not value:
            raise self.fail(
                f"{where}.seeds", f"must be a non-empty list of integers, got {value!r}"
            )
        for s in value:
            if not isinstance(s, int) or isinstance(s, bool):
                raise self.fail(f"{where}.seeds", f"must hold integers, got {s!r}")
        if len(set(value)) != len(value):
            raise self.fail(f"{where}.seeds", f"repeats a seed: {value}")
        return list(value)

    def name(self, value: str, key: str) -> str:
        if not _NAME.match(value):
            raise self.fail(key, f"'{value}' cannot name a folder (letters, digits, . _ + -)")
        return value


def _kind(value: Any) -> str:
    return "nothing" if value is None else type(value).__name__


def load_plan(path: str | Path) -> Plan:
    """Reads and checks a plan; recordings are expanded (globs, seeds) and must exist."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise InputError(path, f"cannot read plan ({e.strerror})") from None
    except yaml.YAMLError as e:
        problem = " ".join(str(e).split())
        raise InputError(path, f"not valid YAML ({problem})") from None
    return parse_plan(data, path)


def parse_plan(data: Any, path: Path) -> Plan:
    check = _Checker(path)
    if data is None:
        raise check.fail("", "empty plan (needs recordings and variants)")
    data = check.mapping(data, "", PLAN_KEYS)
    base = path.parent
    defaults = {
        "seeds": check.seeds(data, "plan"),
        "start": check.integer(data, "start", "plan", 0) or 0,
        "max_frames": check.integer(data, "max_frames", "plan", 1),
    }
    report = data.get("report", True)
    if not isinstance(report, bool):
        raise check.fail("report", f"must be true or false, got {report!r}")

    entries = data.get("recordings")
    if not isinstance(entries, list) or not entries:
        raise check.fail("recordings", f"must be a non-empty list, got {_kind(entries)}")
    recordings: list[Recording] = []
    owner: dict[str, str] = {}
    for i, entry in enumerate(entries):
        where = f"recordings[{i}]"
        if isinstance(entry, str):
            entry = {"path": entry}
        entry = check.mapping(entry, where, RECORDING_KEYS)
        for rec in _expand_recording(check, entry, where, base, defaults):
            if rec.name in owner:
                raise check.fail(
                    where,
                    f"recording name '{rec.name}' is also {owner[rec.name]}'s (give one a `name`)",
                )
            owner[rec.name] = where
            recordings.append(rec)

    entries = data.get("variants")
    if not isinstance(entries, list) or not entries:
        raise check.fail("variants", f"must be a non-empty list, got {_kind(entries)}")
    variants: list[Variant] = []
    seen: dict[str, str] = {}
    for i, entry in enumerate(entries):
        where = f"variants[{i}]"
        variant = _parse_variant(check, check.mapping(entry, where, VARIANT_KEYS), where)
        if variant.name in seen:
            raise check.fail(
                where,
                f"variant name '{variant.name}' is also {seen[variant.name]}'s (give one a `name`)",
            )
        seen[variant.name] = where
        variants.append(variant)
    return Plan(path=path, recordings=recordings, variants=variants, report=report)


def _expand_recording(check: _Checker, entry: Mapping, where: str, base: Path, defaults: dict):
    pattern = check.text(entry, "path", where, required=True)
    gt = check.text(entry, "gt", where)
    own_name = check.text(entry, "name", where)
    seeds = check.seeds(entry, where)
    if SEED in pattern or (gt and SEED in gt):
        seeds = seeds or defaults["seeds"]
        if not seeds:
            raise check.fail(f"{where}.path", f"has {SEED} but no seeds are given")
    elif seeds:
        raise check.fail(f"{where}.seeds", f"given but the path has no {SEED}")
    common = {
        "sensor": check.text(entry, "sensor", where),
        "topic": check.text(entry, "topic", where),
        "format": check.text(entry, "format", where),
        "start": _first(check.integer(entry, "start", where, 0), defaults["start"]),
        "max_frames": _first(check.integer(entry, "max_frames", where, 1), defaults["max_frames"]),
    }
    if common["sensor"] and common["sensor"].endswith((".yaml", ".yml")):
        common["sensor"] = str(_absolute(base, common["sensor"]))

    for seed in seeds or [None]:
        text = pattern if seed is None else pattern.replace(SEED, str(seed))
        paths = _matches(check, base, text, f"{where}.path")
        group = own_name or (_name_of(pattern.replace(SEED, "*")) if seed is not None else None)
        for p in paths:
            name = own_name if own_name and len(paths) == 1 else p.name
            if own_name and seed is not None:
                name = f"{own_name}-seed{seed}"
            name = check.name(name, f"{where}.name" if own_name else f"{where}.path")
            gt_path = None
            if gt:
                gt_path = _absolute(base, gt if seed is None else gt.replace(SEED, str(seed)))
                if not gt_path.is_file():
                    raise check.fail(f"{where}.gt", f"no such file {gt_path}")
            yield Recording(
                name=name,
                path=str(p),
                group=group or name,
                seed=seed,
                gt=None if gt_path is None else str(gt_path),
                **common,
            )


def _first(value, default):
    return default if value is None else value


def _name_of(pattern: str) -> str:
    return Path(pattern.rstrip("/")).name


def _absolute(base: Path, text: str) -> Path:
    p = Path(text).expanduser()
    return (p if p.is_absolute() else base / p).resolve()


def _matches(check: _Checker, base: Path, text: str, key: str) -> list[Path]:
    if glob.has_magic(text):
        full = str(_absolute(base, text)) if not Path(text).is_absolute() else text
        found = sorted(Path(p).resolve() for p in glob.glob(full))
        if not found:
            raise check.fail(key, f"'{text}' matches nothing")
        return found
    p = _absolute(base, text)
    if not p.exists():
        raise check.fail(key, f"no such file or folder {p}")
    return [p]


def _parse_variant(check: _Checker, entry: Mapping, where: str) -> Variant:
    if entry.get("peer") is not None:
        return _parse_peer(check, entry, where)
    loop = entry.get("loop", "fn")
    if loop not in LOOP_METHODS:
        raise check.fail(
            f"{where}.loop", f"unknown loop method {loop!r} (choose from {', '.join(LOOP_METHODS)})"
        )
    name = check.text(entry, "name", where) or loop
    name = check.name(name, f"{where}.name")
    config = entry.get("config") or {}
    if not isinstance(config, Mapping):
        raise check.fail(f"{where}.config", f"must be a mapping of sections, got {_kind(config)}")
    _check_config(check, config, f"{where}.config")
    candidates = entry.get("loop_candidates")
    if candidates is not None and candidates not in LOOP_CANDIDATES:
        raise check.fail(
            f"{where}.loop_candidates",
            f"must be one of {', '.join(LOOP_CANDIDATES)}, got {candidates!r}",
        )
    dynamic = entry.get("dynamic_removal", True)
    if not isinstance(dynamic, bool):
        raise check.fail(f"{where}.dynamic_removal", f"must be true or false, got {dynamic!r}")
    return Variant(
        name=name,
        loop=loop,
        config=_plain(config),
        loop_candidates=candidates,
        dynamic_removal=dynamic,
    )


def _parse_peer(check: _Checker, entry: Mapping, where: str) -> Variant:
    from legofn.peers import PEERS

    peer = entry["peer"]
    if peer not in PEERS:
        raise check.fail(f"{where}.peer", f"unknown peer {peer!r} (choose from {', '.join(PEERS)})")
    for key in OUR_KEYS:
        if key in entry:
            raise check.fail(f"{where}.{key}", f"does not apply to a peer ({peer})")
    name = check.name(check.text(entry, "name", where) or peer, f"{where}.name")
    return Variant(name=name, loop="none", peer=peer)


def _check_config(check: _Checker, config: Mapping, key: str) -> None:
    """The overrides against the pipeline's schema (keys and types), as `legofn run --config`."""
    default_config, merge_config = config_api()
    try:
        merge_config(default_config(), config)
    except InputError as e:
        raise check.fail(key, e.problem) from None


def config_api():
    """The pipeline's configuration functions (default_config, merge_config)."""
    from legofn.config import default_config, merge_config

    return default_config, merge_config


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value
