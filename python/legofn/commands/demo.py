"""`legofn demo` (not built yet)."""

from __future__ import annotations

import argparse
import sys

from legofn.commands import add_command


def add_parser(sub) -> argparse.ArgumentParser:
    return add_command(sub, "demo", "(not built yet)", "legofn demo --help")


def main(args: argparse.Namespace) -> int:
    print("legofn demo: not built yet", file=sys.stderr)
    return 2
