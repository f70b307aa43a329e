"""``python -m parapath``: the command line."""

from .cli.main import run

run()
