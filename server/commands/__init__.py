"""Subcommands of `walker`; every public module here defines `register(subparsers)`."""
