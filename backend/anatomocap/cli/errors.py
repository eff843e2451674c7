"""How every ``anatomocap`` command reports an expected failure."""

from __future__ import annotations

import functools

import typer

from anatomocap.core.errors import AnatomocapError


def fails_cleanly(command):
    """Report expected failures (:class:`AnatomocapError`) as one clear line on stderr and exit 2 (nothing has
    been written)."""

    @functools.wraps(command)
    def run(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except AnatomocapError as exc:
            typer.echo(f"error [{exc.type}]: {exc.detail}", err=True)
            raise typer.Exit(2) from None

    return run
