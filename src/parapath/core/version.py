"""The version of parapath (one place; the package metadata and the reports read it)."""

__version__ = "0.1.0"
