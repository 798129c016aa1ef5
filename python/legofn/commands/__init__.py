"""One module per `legofn` subcommand; each provides add_parser(sub) and main(args)."""

from __future__ import annotations

import argparse


def add_command(sub, name: str, help: str, example: str, description: str = ""):
    """Registers a subcommand whose --help ends with a usage example."""
    return sub.add_parser(
        name,
        help=help,
        description=description or help,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
