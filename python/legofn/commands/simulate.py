"""`legofn simulate` (not built yet)."""

from __future__ import annotations

import argparse
import sys

from legofn.commands import add_command


def add_parser(sub) -> argparse.ArgumentParser:
    return add_command(sub, "simulate", "(not built yet)", "legofn simulate --help")


def main(args: argparse.Namespace) -> int:
    print("legofn simulate: not built yet", file=sys.stderr)
    return 2
