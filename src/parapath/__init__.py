"""parapath: energy- and time-optimal trajectory planning for parallel manipulators."""

__version__ = "0.1.0"
