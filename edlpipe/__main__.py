"""``python -m edlpipe`` = the ``edlpipe`` command."""

from .cli import main

main()
