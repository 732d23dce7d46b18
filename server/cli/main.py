"""The `walker` command line. Each subcommand lives in its own module of `server.cli` and exposes
`register(subparsers)`; this module only discovers and dispatches them.

Bad arguments print a one-line error and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from ._common import CommandError

_NOT_COMMANDS = {"main", "__main__"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="walker", description="Spring-mass walker: simulate, analyse, serve.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    package = __name__.rpartition(".")[0]
    for info in sorted(pkgutil.iter_modules(sys.modules[package].__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name in _NOT_COMMANDS:
            continue
        importlib.import_module(f"{package}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except (CommandError, ValueError) as exc:
        print(f"walker {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"walker {args.command}: interrupted", file=sys.stderr)
        return 130
