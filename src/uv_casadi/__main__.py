"""``python -m uv_casadi`` runs the command line."""

from .cli.main import run

run()
