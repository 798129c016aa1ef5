"""`legofn batch` plans, checked without Ray: one-line errors naming the plan and the key, the
expansion of globs, seeds and variants into tasks, and the command refusing a bad plan before
anything starts. The runs on a Ray cluster are in tests/integration/test_batch.py."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from legofn.batch import load_plan, tasks_for_plan
from legofn.cli import main as cli_main
from legofn.errors import InputError


def _plan(tmp_path: Path, data) -> Path:
    path = tmp_path / "plan.yaml"
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _error(path: Path) -> str:
    with pytest.raises(InputError) as e:
        load_plan(path)
    message = str(e.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


@pytest.fixture
def folders(tmp_path):
    for name in ("a", "b", "s-seed0", "s-seed1"):
        (tmp_path / "data" / name).mkdir(parents=True)
    (tmp_path / "data" / "gt.txt").write_text("")
    return tmp_path / "data"


@pytest.mark.parametrize(
    ("plan", "key", "problem"),
    [
        ("recordings: [", "", "not valid YAML"),
        ("", "", "empty plan"),
        ("[1, 2]", "", "must be a mapping"),
        ({"recordings": [{"path": "data/a"}], "variants": [{}], "runs": 3}, "runs", "unknown key"),
        ({"variants": [{}]}, "recordings", "must be a non-empty list"),
        ({"recordings": [{"path": "data/a"}]}, "variants", "must be a non-empty list"),
        ({"recordings": [{"sensor": "rs16"}], "variants": [{}]}, "recordings[0].path", "missing"),
        ({"recordings": ["data/nope"], "variants": [{}]}, "recordings[0].path", "no such file"),
        ({"recordings": ["data/*.bag"], "variants": [{}]}, "recordings[0].path", "matches nothing"),
        (
            {"recordings": [{"path": "data/a", "colour": 1}], "variants": [{}]},
            "recordings[0].colour",
            "unknown key",
        ),
        (
            {"recordings": [{"path": "data/a", "gt": "data/none.txt"}], "variants": [{}]},
            "recordings[0].gt",
            "no such file",
        ),
        (
            {"recordings": [{"path": "data/a", "max_frames": 0}], "variants": [{}]},
            "recordings[0].max_frames",
            "integer >= 1",
        ),
        ({"recordings": ["data/a", "data/a"], "variants": [{}]}, "recordings[1]", "also"),
        (
            {"recordings": [{"path": "data/s-seed{seed}"}], "variants": [{}]},
            "recordings[0].path",
            "no seeds",
        ),
        (
            {"recordings": [{"path": "data/a", "seeds": [1]}], "variants": [{}]},
            "recordings[0].seeds",
            "has no {seed}",
        ),
        (
            {"recordings": [{"path": "data/s-seed{seed}", "seeds": [0, 7]}], "variants": [{}]},
            "recordings[0].path",
            "s-seed7",
        ),
        ({"recordings": ["data/a"], "variants": [{"loop": "ndt"}]}, "variants[0].loop", "'ndt'"),
        (
            {"recordings": ["data/a"], "variants": [{"loop": "fn"}, {"loop": "fn"}]},
            "variants[1]",
            "also",
        ),
        ({"recordings": ["data/a"], "variants": [{"name": "a/b"}]}, "variants[0].name", "folder"),
        (
            {"recordings": ["data/a"], "variants": [{"config": {"loop": {"radius": 3}}}]},
            "variants[0].config",
            "unknown config key 'loop.radius'",
        ),
        (
            {"recordings": ["data/a"], "variants": [{"config": {"loop": {"time_gap_s": "x"}}}]},
            "variants[0].config",
            "must be float",
        ),
        (
            {"recordings": ["data/a"], "variants": [{"peer": "cartographer"}]},
            "variants[0].peer",
            "unknown peer 'cartographer'",
        ),
        (
            {"recordings": ["data/a"], "variants": [{"peer": "kiss-icp", "loop": "fn"}]},
            "variants[0].loop",
            "does not apply to a peer",
        ),
        (
            {"recordings": ["data/a"], "variants": [{"loop_candidates": "all"}]},
            "variants[0].loop_candidates",
            "must be one of",
        ),
    ],
)
def test_plan_errors_name_the_plan_and_the_key(tmp_path, folders, plan, key, problem):
    message = _error(_plan(tmp_path, plan))
    rest = message.split(": ", 1)[1]
    if key:
        assert rest.startswith(f"{key}: "), message
    assert problem in rest, message


def test_plan_expands_globs_seeds_and_variants(tmp_path, folders):
    plan = load_plan(
        _plan(
            tmp_path,
            {
                "recordings": [
                    {"path": "data/[ab]", "sensor": "rs16", "gt": "data/gt.txt"},
                    {"path": "data/s-seed{seed}", "seeds": [1, 0], "max_frames": 5},
                ],
                "variants": [
                    {"loop": "fn"},
                    {
                        "name": "icp-wide",
                        "loop": "icp",
                        "config": {"loop": {"search_radius_m": 10}},
                    },
                ],
                "max_frames": 20,
            },
        )
    )
    names = [(r.name, r.group, r.seed, r.max_frames) for r in plan.recordings]
    assert names == [
        ("a", "a", None, 20),
        ("b", "b", None, 20),
        ("s-seed1", "s-seed*", 1, 5),
        ("s-seed0", "s-seed*", 0, 5),
    ]
    assert plan.recordings[0].gt == str((folders / "gt.txt").resolve())
    assert [v.name for v in plan.variants] == ["fn", "icp-wide"]
    tasks = tasks_for_plan(plan, tmp_path / "out")
    assert len(tasks) == 8
    assert tasks[1].out_dir == str((tmp_path / "out" / "a" / "icp-wide").resolve())
    assert tasks[1].config == {"loop": {"search_radius_m": 10}}
    # the hash follows what decides the result: the overrides and the run arguments
    assert len({t.config_hash for t in tasks}) == 8
    again = tasks_for_plan(load_plan(tmp_path / "plan.yaml"), tmp_path / "out")
    assert [t.config_hash for t in again] == [t.config_hash for t in tasks]


def test_batch_command_rejects_a_bad_plan_in_one_line(tmp_path, folders, capsys):
    plan = _plan(tmp_path, {"recordings": ["data/a"], "variants": [{"loop": "ndt"}]})
    assert cli_main(["batch", str(plan), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"legofn batch: error: {plan}: variants[0].loop: ")
    assert "\n" not in err and not (tmp_path / "out").exists()
