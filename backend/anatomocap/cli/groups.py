"""The one way this command's groups are made: typer apps with click's plain help and error formatting.

Typer formats help and usage errors with Rich when it is installed (it is, for other packages), and importing
its formatter takes ≈ 0.2 s, which every ``--help`` and every mistyped option would pay (the start-up goal is
0.5 s for the whole command). Plain formatting lists the same commands, options and messages.
"""

from __future__ import annotations

import typer


def command_group(**options) -> typer.Typer:
    """``typer.Typer(**options)`` without Rich formatting."""
    return typer.Typer(rich_markup_mode=None, **options)
