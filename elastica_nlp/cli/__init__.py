"""The command line `elastica-nlp`."""

from .app import main

__all__ = ["main"]
