"""Command-line interface: ``handeye SUBCOMMAND``; each subcommand is a module with
``add_parser(subparsers)`` and ``run(args) -> int``."""
