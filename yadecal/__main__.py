"""`python -m yadecal` is the `yadecal` command."""

from yadecal.cli import main

main()
