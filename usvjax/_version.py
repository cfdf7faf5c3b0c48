"""The package version, in one place (recorded in every run folder's manifest)."""

__version__ = "0.1.0"
