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

    from pdmp_cli.core.checks import check_trajectory
    from pdmp_cli.io.tabular import read_samples

    raw = read_samples(trajectory, columns=columns)
    t = raw.t
    t_s = (t - t[0]).astype(float) * 1e-9 if t.dtype.kind in "iu" else np.asarray(t, float)
    report = check_trajectory(t_s, raw.q_wxyz, tol=tol)
    lines = [f"{raw.name}: {report.samples} samples"]
    for r in report.results:
        where = (
            ""
            if r.worst_row is None
            else f" (worst at line {r.worst_row + raw.row_offset}: {r.worst_value:.3g})"
        )
        lines.append(f"  {'ok  ' if r.ok else 'FAIL'} {r.name}: {r.expected}{where}")
    lines.append("PASS" if report.ok else "FAIL")
    output.emit(("\n".join(lines) + "\n").encode(), None)
    if not report.ok:
        raise typer.Exit(1)
