"""`legofn config --dump`: the configuration a run would use, as YAML."""

from __future__ import annotations

import argparse
import sys

import yaml

from legofn.commands import add_command


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "config",
        "print the resolved configuration (C++ defaults < --config FILE < flags)",
        "legofn config --dump --sensor rs16 --config my.yaml > resolved.yaml",
    )
    p.add_argument("--dump", action="store_true", help="print the resolved YAML (the default)")
    p.add_argument("--config", help="YAML file overriding the defaults")
    p.add_argument("--sensor", help="sensor preset name or YAML file")
    p.add_argument("--loop", help="loop closure method, as for `legofn run`")
    p.add_argument("--loop-candidates", help="loop candidates, as for `legofn run`")
    p.add_argument("--no-dynamic-removal", action="store_true", help="as for `legofn run`")
    return p


def main(args: argparse.Namespace) -> int:
    from legofn.commands.run import build_config
    from legofn.pipeline import Pipeline

    config = build_config(args)
    sensor = config.pop("sensor", None)
    # Through the pipeline, so that what is printed is what a run would resolve and check.
    resolved = Pipeline(config, sensor=sensor).resolved_config()
    if sensor is None:
        resolved["sensor"] = "auto"  # `legofn run` picks it from the data
    sys.stdout.write(yaml.safe_dump(resolved, sort_keys=False))
    return 0
