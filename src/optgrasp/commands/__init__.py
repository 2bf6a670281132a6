"""Implementations of the ``optgrasp`` subcommands, one module per area."""
