"""``python -m rotorstab`` runs the command-line tool."""

from rotorstab.cli import main

main()
