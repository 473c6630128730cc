"""``pdmp check``: is a trajectory CSV a valid orientation trajectory?"""

from __future__ import annotations

from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import Columns, paragraphs

HELP = paragraphs(
    """Check a trajectory CSV: unit norm, sign continuity, finite values, increasing time.

Prints one line per check (worst line of the file and its value); exit 0 when all pass, 1 when
one fails.

Example:

  pdmp generate model.json --cycles 10 | pdmp check - --tol 1e-12
"""
)


def check_command(
    trajectory: Annotated[
        str, typer.Argument(help="Trajectory CSV, or - for stdin.", metavar="TRAJ")
    ],
    tol: Annotated[float, typer.Option(help="Largest accepted | |q| - 1 |.", min=0.0)] = 1e-9,
    columns: Columns = None,
) -> None:
    import numpy as np

    from pdmp_cli.core.checks import TrajectoryChecker
    from pdmp_cli.io.tabular import read_sample_chunks

    # In pieces: `pdmp generate --duration 10000 | pdmp check -` runs in bounded memory.
    checker = TrajectoryChecker(tol=tol)
    name, offset, t0 = trajectory, None, None
    for raw in read_sample_chunks(trajectory, columns=columns, others=True):
        if t0 is None:
            name, offset = raw.name, raw.row_offset
            finite = raw.t[np.isfinite(raw.t)] if raw.t.dtype.kind == "f" else raw.t
            t0 = finite[0] if len(finite) else 0  # a NaN first stamp is a fault, not the origin
        others = dict(raw.others or {})
        if raw.p_xyz is not None:
            others.update(zip("xyz", raw.p_xyz.T, strict=True))
        checker.feed(raw.seconds_from(t0), raw.q_wxyz, others)
    report = checker.report()
    lines = [f"{name}: {report.samples} samples"]
    for r in report.results:
        if r.worst_row is None:
            where = ""
        else:
            line = offset[r.worst_row] if np.ndim(offset) else r.worst_row + offset
            where = f" (worst at line {line}: {r.worst_value:.3g})"
        lines.append(f"  {'ok  ' if r.ok else 'FAIL'} {r.name}: {r.expected}{where}")
    lines.append("PASS" if report.ok else "FAIL")
    output.emit(("\n".join(lines) + "\n").encode(), None)
    if not report.ok:
        raise typer.Exit(1)
