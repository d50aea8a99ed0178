"""The version of the package (one place: hatch reads it from here)."""

__version__ = "0.1.0"
