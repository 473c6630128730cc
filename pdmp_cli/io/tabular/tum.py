"""TUM trajectory files (``timestamp tx ty tz qx qy qz qw``), recognised and read."""

from __future__ import annotations

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.tabular.columns import is_number
from pdmp_cli.io.tabular.plan import RawSamples


def _looks_like_tum(lines: list[str]) -> bool:
    """TUM layout: rows of 8 whitespace-separated numbers (``#`` comments allowed)."""
    for line in lines:
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = s.split()
        return "," not in s and len(cells) == 8 and all(is_number(c) for c in cells)
    return False


def _says_tum(name: str, lines: list[str]) -> bool:
    """Whether a headerless 8-column file declares itself TUM (``timestamp tx ty tz qx qy qz
    qw``): a ``.tum`` name, or a ``#`` comment before the data (as the TUM benchmark's files and
    pdmp's own have). Column values cannot tell: any order of a unit quaternion is unit."""
    if name.lower().endswith(".tum"):
        return True
    for line in lines:
        s = line.strip()
        if not s:
            continue
        return s.startswith("#")
    return False


def _read_tum(name: str, lines: list[str], digest: str) -> RawSamples:
    """``timestamp tx ty tz qx qy qz qw`` (seconds; scalar last), ``#`` comment lines."""
    numbers = [i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbers:
        raise InputError(
            f"{name}: no data rows; expected TUM rows 'timestamp tx ty tz qx qy qz qw'"
        )
    rows = []
    for i in numbers:
        cells = lines[i].split()
        if len(cells) != 8:
            raise InputError(
                f"{name}: line {i + 1} has {len(cells)} fields, expected 8 "
                "(TUM: timestamp tx ty tz qx qy qz qw)"
            )
        rows.append([float(c) if is_number(c) else np.nan for c in cells])
    table = np.asarray(rows, dtype=float)
    return RawSamples(
        name=name,
        t=table[:, 0],
        q_wxyz=quat.wxyz_from_xyzw(table[:, 4:8]),
        sha256=digest,
        row_offset=np.asarray(numbers) + 1,
        p_xyz=table[:, 1:4],
        columns=(
            "timestamp",
            "qw",
            "qx",
            "qy",
            "qz",
            "tx",
            "ty",
            "tz",
        ),  # TUM's columns 1, 8, 5-7, 2-4
        header_rows=0,
        layout="TUM",
    )
