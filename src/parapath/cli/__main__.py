"""``python -m parapath.cli``: the command line."""

from .main import run

run()
