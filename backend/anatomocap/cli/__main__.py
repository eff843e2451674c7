"""``python -m anatomocap.cli``: the ``anatomocap`` command."""

from anatomocap.cli.main import main

main()
