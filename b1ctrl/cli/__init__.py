"""Command line ``b1ctrl``: argument parsing and one module per command group (only here is argparse used)."""
from b1ctrl.cli.main import main

__all__ = ["main"]
