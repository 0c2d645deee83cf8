"""The package version, in one place (read by pyproject.toml and recorded in state files)."""

__version__ = "0.1.0"
