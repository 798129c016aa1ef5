"""`legofn compare` (not built yet)."""

from __future__ import annotations

import argparse
import sys

from legofn.commands import add_command


def add_parser(sub) -> argparse.ArgumentParser:
    return add_command(sub, "compare", "(not built yet)", "legofn compare --help")


def main(args: argparse.Namespace) -> int:
    print("legofn compare: not built yet", file=sys.stderr)
    return 2
