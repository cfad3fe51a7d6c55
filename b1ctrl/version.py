"""Package version (ground floor: imported by the CLI and the writers of metadata)."""

__version__ = "0.1.0"
