"""One config path: every C++ config field is reachable from Python and YAML, the defaults come
from C++ only, and C++ defaults < --config FILE < the flags actually given."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from legofn import _core
from legofn.config import default_config
from legofn.pipeline import Pipeline

ROOT = Path(__file__).resolve().parents[2]
HEADERS = sorted((ROOT / "cpp" / "include" / "legofn").rglob("*.hpp"))

# Bound config structs: C++ name -> the bound class.
STRUCTS = [
    "PipelineConfig",
    "FrontEndConfig",
    "RangeImageConfig",
    "GroundSegmentationConfig",
    "ClusteringConfig",
    "FeatureExtractionConfig",
    "OdometryConfig",
    "KeyframeConfig",
    "MappingConfig",
    "ScanContextConfig",
    "LoopConfig",
    "DynamicRemovalConfig",
    "PoseGraphConfig",
    "RegistrationOptions",
]
MEMBER = re.compile(r"^\s*(?:const\s+)?[\w:<>, ]+?[\s&*]+(\w+)\s*(?:=[^;]*)?(?:\{[^;]*\})?;")


def header_fields(struct: str) -> set[str]:
    """Data members of `struct Name { ... };` in the public headers (comments stripped)."""
    for path in HEADERS:
        text = re.sub(r"//[^\n]*", "", path.read_text())
        m = re.search(rf"\bstruct {struct} \{{", text)
        if not m:
            continue
        depth, i = 1, m.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(text[i], 0)
            i += 1
        body = text[m.end() : i - 1]
        fields = set()
        for statement in body.split(";"):
            line = " ".join(statement.split()) + ";"
            declared = line.split("=")[0]  # a "(" before any "=": a function, not a field
            if "(" in declared or line.startswith(("using ", "static ", "enum ", "struct ")):
                continue
            f = MEMBER.match(line)
            if f:
                fields.add(f.group(1))
        return fields
    raise AssertionError(f"struct {struct} not found in cpp/include")


def bound_fields(obj) -> set[str]:
    return {n for n in dir(type(obj)) if isinstance(getattr(type(obj), n, None), property)}


@pytest.mark.parametrize("struct", STRUCTS)
def test_every_cpp_field_is_bound(struct):
    fields = header_fields(struct)
    assert fields, struct
    assert bound_fields(getattr(_core, struct)()) == fields


def test_every_pipeline_field_is_in_the_yaml():
    def count(d):
        return sum(count(v) if isinstance(v, dict) else 1 for v in d.values())

    documented = yaml.safe_load((ROOT / "config" / "default.yaml").read_text())
    assert documented == default_config()
    expected = sum(len(header_fields(s)) for s in STRUCTS if s != "RegistrationOptions")
    nested = len(STRUCTS) - 2  # each struct but the root (and the registration's) is a key
    assert count(default_config()) == expected - nested


def test_enums_read_and_write_by_name():
    cfg = Pipeline(
        {"loop": {"method": "icp", "candidates": "both"}, "pose_graph": {"robust_loss": "huber"}},
        sensor="vlp16",
    ).resolved_config()
    assert (cfg["loop"]["method"], cfg["loop"]["candidates"]) == ("icp", "both")
    assert cfg["pose_graph"]["robust_loss"] == "huber"


def _dump(*flags: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-m", "legofn", "config", "--dump", *flags],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return yaml.safe_load(out)


def test_file_overrides_defaults_and_flags_override_the_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("sensor: rs16\nloop: {method: icp, search_radius_m: 10}\n")
    from_file = _dump("--config", str(path))
    assert from_file["loop"]["method"] == "icp"  # not the --loop default
    assert from_file["loop"]["search_radius_m"] == 10.0
    assert from_file["sensor"] == "rs16"
    flagged = _dump("--config", str(path), "--loop", "none", "--sensor", "hdl64")
    assert (flagged["loop"]["method"], flagged["sensor"]) == ("none", "hdl64")
    assert flagged["loop"]["search_radius_m"] == 10.0
    defaults = _dump()
    assert defaults["loop"]["method"] == default_config()["loop"]["method"]
    assert defaults["sensor"] == "auto"


def test_run_reads_the_loop_method_from_the_config_file(tmp_path):
    from legofn.cli import build_parser
    from legofn.commands.run import build_config

    path = tmp_path / "c.yaml"
    path.write_text("loop: {method: icp}\n")
    args = build_parser().parse_args(["run", "data", "--config", str(path)])
    assert build_config(args)["loop"]["method"] == "icp"
    args = build_parser().parse_args(["run", "data", "--config", str(path), "--loop", "gicp"])
    assert build_config(args)["loop"]["method"] == "gicp"


def test_align_takes_its_defaults_from_cpp():
    import inspect

    from legofn.registration import align

    o = _core.RegistrationOptions()
    params = inspect.signature(align).parameters
    assert all(params[k].default is None for k in ("num_threads", "max_iterations", "seed"))
    assert (o.max_iterations, o.num_threads) == (64, 1)  # as documented in align()
