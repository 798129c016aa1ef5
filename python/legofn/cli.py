"""`legofn` command line. Each subcommand lives in legofn.commands.<name> and provides
`add_parser(subparsers)` and `main(args) -> int`."""

from __future__ import annotations

import argparse
import importlib
import sys

from legofn import __version__
from legofn.errors import LegofnError

COMMANDS = ["run", "info", "demo", "simulate", "eval", "compare", "config", "batch", "ros"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="legofn",
        description="LeGO-LOAM-FN: LiDAR SLAM for orchards and other field sites.",
    )
    parser.add_argument("--version", action="version", version=f"legofn {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"legofn.commands.{name}")
        p = module.add_parser(sub)
        p.set_defaults(_main=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_main", None):
        parser.print_help()
        return 2
    try:
        return int(args._main(args) or 0)
    except LegofnError as e:
        print(f"legofn {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"legofn {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
