"""``pdmp check``: is a trajectory CSV a valid orientation trajectory?"""

from __future__ import annotations

from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import Columns, paragraphs
from pdmp_cli.cli.readers import first_line

HELP = paragraphs(
    """Check a trajectory CSV: unit norm, sign continuity, finite values, increasing time.

An SPD profile (columns t,k11,k12,..., as pdmp generate writes for an spd model) is checked for
symmetry, positive definiteness (the smallest eigenvalue), the condition number (at most 1e8),
the eigenvalue columns l1..ln against the matrices (relative --tol), finite values and
increasing time.

Prints one line per check (worst line of the file and its value); exit 0 when all pass, 1 when
one fails.

Examples:

  pdmp generate model.json --cycles 10 | pdmp check - --tol 1e-12

  pdmp generate stiffness.json --cycles 10 | pdmp check -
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
    from pdmp_cli.io.spd_table import is_spd_header

    if is_spd_header(first_line(trajectory)):
        _check_spd(trajectory, tol)
        return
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


def _check_spd(source: str, tol: float) -> None:
    """``pdmp check`` of an SPD profile: one line per check, exit 1 when one fails."""
    import numpy as np

    from pdmp_cli.core.spd import MAX_CONDITION, SYMMETRY_TOL
    from pdmp_cli.io.spd_table import read_matrices

    table = read_matrices(source)
    k, lines = table.k, table.lines
    finite = np.all(np.isfinite(k), axis=(1, 2)) & np.isfinite(table.t_s)
    sym = 0.5 * (k + np.swapaxes(k, 1, 2))
    lam = np.linalg.eigvalsh(np.where(finite[:, None, None], sym, np.eye(k.shape[-1])))
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(lam[:, 0] > 0, lam[:, -1] / lam[:, 0], np.inf)
    results = [
        ("finite", "every entry and time finite", ~finite, None),
        (
            "symmetric",
            f"|K - K^T| / |K| <= {SYMMETRY_TOL:g}",
            ~(table.asymmetry <= SYMMETRY_TOL),
            table.asymmetry,
        ),
        ("positive definite", "smallest eigenvalue > 0", ~(lam[:, 0] > 0), lam[:, 0]),
        (
            "condition number",
            f"largest / smallest eigenvalue <= {MAX_CONDITION:.0e}",
            ~(cond <= MAX_CONDITION),
            cond,
        ),
    ]
    if len(k) > 1:
        steps = np.diff(table.t_s)
        results.append(("time", "strictly increasing", np.r_[False, ~(steps > 0)], None))
    if table.eigenvalues is not None:
        scale = np.maximum(np.abs(lam[:, -1]), 1e-300)
        dev = np.max(np.abs(table.eigenvalues - lam), axis=1) / scale
        results.append(("eigenvalues", f"l1..ln match the matrices within {tol:g}", dev > tol, dev))
    out = [f"{table.name}: {len(k)} samples, {k.shape[-1]} x {k.shape[-1]} matrices"]
    out.append(
        f"  smallest eigenvalue {np.min(lam[:, 0]):.6g}, largest {np.max(lam[:, -1]):.6g}, "
        f"largest condition number {np.max(cond):.6g}"
    )
    ok = True
    for label, expected, bad, value in results:
        where = ""
        if np.any(bad):
            ok = False
            row = int(np.argmax(bad))
            shown = "" if value is None else f": {value[row]:.3g}"
            where = f" (first at line {lines[row]}{shown})"
        out.append(f"  {'FAIL' if np.any(bad) else 'ok  '} {label}: {expected}{where}")
    out.append("PASS" if ok else "FAIL")
    output.emit(("\n".join(out) + "\n").encode(), None)
    if not ok:
        raise typer.Exit(1)
