"""`walker`, the command line: `main(argv)` (the console script) and one module per subcommand
(`simulate`, `gaits`, `map`, `branches`, `report`, `serve`), each exposing
`register(subparsers)`; `_common` holds the shared model-parameter arguments and `CommandError`
(one line, exit status 2). The only package that parses argv; it may import everything else in
`server`.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
