"""``python -m scraperflow`` runs the command-line interface."""

from scraperflow.cli import main

main()
