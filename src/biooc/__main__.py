"""Entry point for ``python -m biooc``."""

from biooc.cli import main

main()
