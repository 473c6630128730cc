"""The shared input options of fit, ingest, inspect and plot, turned into one read."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pdmp_cli.cli import output

if TYPE_CHECKING:
    from pdmp_cli.core.trajectory import Trajectory
    from pdmp_cli.io.sources import ReadOptions, Source


def read_options(**kwargs: Any) -> ReadOptions:
    """:class:`ReadOptions` from the command's option values (enums to their values)."""
    from pdmp_cli.io.sources import ReadOptions

    clean = {k: getattr(v, "value", v) for k, v in kwargs.items()}
    return ReadOptions(**clean)


def load(source_arg: str, opts: ReadOptions) -> tuple[Trajectory, Source]:
    """Open, read, validate and crop an input; temporary spools are removed afterwards."""
    from pdmp_cli.io.sources import load_trajectory, open_source

    source = open_source(source_arg, opts.format)
    progress = output.Progress("reading")
    try:
        traj = load_trajectory(source, opts, progress)
    finally:
        progress.close()
        source.cleanup()
    return traj, source
