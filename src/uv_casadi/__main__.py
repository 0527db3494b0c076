"""``python -m uv_casadi`` runs the command line."""

from .cli import run

run()
