"""``python -m rotorstab`` runs the command-line tool."""

from rotorstab.launch import main

main()
