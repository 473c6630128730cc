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

    from pdmp_cli.cli.readers import may_name_matrix_entries
    from pdmp_cli.core.rotations.checks import TrajectoryChecker

    header = first_line(trajectory)
    carried = False
    if may_name_matrix_entries(header):  # (else the SPD reader is not even imported)
        from pdmp_cli.io.spd_table import is_spd_header, matrix_and_quaternion_columns

        if is_spd_header(header):
            _check_spd(trajectory, tol)
            return
        carried = all(matrix_and_quaternion_columns(header))
    from pdmp_cli.io.tabular import read_sample_chunks

    # In pieces: `pdmp generate --duration 10000 | pdmp check -` runs in bounded memory.
    checker = TrajectoryChecker(tol=tol)
    stiffness = _spd_checker(tol) if carried else None
    name, offset, t0 = trajectory, None, None
    for raw in read_sample_chunks(trajectory, columns=columns, others=True):
        if t0 is None:
            name, offset = raw.name, raw.row_offset
            finite = raw.t[np.isfinite(raw.t)] if raw.t.dtype.kind == "f" else raw.t
            t0 = finite[0] if len(finite) else 0  # a NaN first stamp is a fault, not the origin
        if stiffness is not None:
            from pdmp_cli.io.spd_table import matrices_from_columns

            k, asymmetry, eigenvalues = matrices_from_columns(dict(raw.others or {}), name)
            stiffness.feed(k, asymmetry=asymmetry, eigenvalues=eigenvalues)
        others = dict(raw.others or {})
        if raw.p_xyz is not None:
            others.update(zip("xyz", raw.p_xyz.T, strict=True))
        checker.feed(raw.seconds_from(t0), raw.q_wxyz, others, groups=others.get("rollout"))
    report = checker.report()
    lines = [f"{name}: {report.samples} samples"]
    for r in report.results:
        if r.worst_row is None:
            where = ""
        else:
            line = offset[r.worst_row] if np.ndim(offset) else r.worst_row + offset
            where = f" (worst at line {line}: {r.worst_value:.3g})"
        lines.append(f"  {'ok  ' if r.ok else 'FAIL'} {r.name}: {r.expected}{where}")
    ok = report.ok
    if stiffness is not None and stiffness.size is not None:

        def line_of(row: int) -> int:
            return int(offset[row]) if np.ndim(offset) else row + offset

        more, spd_ok = _spd_lines(stiffness, line_of)
        n = stiffness.size
        lines.append(f"  stiffness {n} x {n}:" + more[0].removeprefix(" "))
        lines.extend("  " + line for line in more[1:])
        ok = ok and spd_ok
    lines.append("PASS" if ok else "FAIL")
    output.emit(("\n".join(lines) + "\n").encode(), None)
    if not ok:
        raise typer.Exit(1)


def _check_spd(source: str, tol: float) -> None:
    """``pdmp check`` of an SPD profile: one line per check, exit 1 when one fails."""
    from pdmp_cli.io.spd_table import read_matrices

    table = read_matrices(source)
    if len(table.k) == 0:
        from pdmp_cli.core.errors import InputError

        raise InputError(f"{table.name}: no samples to check (a header only)")
    n = table.k.shape[-1]
    checker = _spd_checker(tol)
    checker.feed(table.k, t=table.t_s, asymmetry=table.asymmetry, eigenvalues=table.eigenvalues)
    lines, ok = _spd_lines(checker, lambda row: int(table.lines[row]))
    head = f"{table.name}: {len(table.k)} samples, {n} x {n} matrices"
    output.emit(("\n".join([head, *lines, "PASS" if ok else "FAIL"]) + "\n").encode(), None)
    if not ok:
        raise typer.Exit(1)


def _spd_checker(tol: float):
    from pdmp_cli.core.methods.spd import MAX_CONDITION, SYMMETRY_TOL
    from pdmp_cli.core.rotations.checks import SpdChecker

    return SpdChecker(tol=tol, symmetry_tol=SYMMETRY_TOL, max_condition=MAX_CONDITION)


def _spd_lines(checker, line_of) -> tuple[list[str], bool]:
    """A summary line and one line per check of an :class:`SpdChecker`; whether all pass."""
    out = [
        f"  smallest eigenvalue {checker.smallest:.6g}, largest {checker.largest:.6g}, "
        f"largest condition number {checker.condition:.6g}"
    ]
    ok = True
    for r in checker.report():
        where = ""
        if not r.ok:
            ok = False
            shown = "" if r.worst_value != r.worst_value else f": {r.worst_value:.3g}"  # NaN
            where = f" (first at line {line_of(r.worst_row)}{shown})"
        out.append(f"  {'ok  ' if r.ok else 'FAIL'} {r.name}: {r.expected}{where}")
    return out, ok
