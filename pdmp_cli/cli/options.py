"""Options shared by several commands, declared once."""

from __future__ import annotations

import math
from enum import Enum
from typing import Annotated

import typer

Output = Annotated[
    str | None,
    typer.Option(
        "--output", "-o", help="Write here (atomically) instead of stdout.", metavar="PATH"
    ),
]
Columns = Annotated[
    str | None,
    typer.Option(
        help="Header names 'time,w,x,y,z' to use instead of detecting the columns.",
        metavar="T,W,X,Y,Z",
    ),
]
DropInvalid = Annotated[
    bool,
    typer.Option(
        "--drop-invalid",
        help="Drop rows with missing/NaN values, zero or far non-unit quaternions, or time not "
        "after the previous row, instead of refusing the file.",
    ),
]


def parse_floats(text: str, count: int, option: str) -> list[float]:
    """``"a,b,c"`` -> floats, exactly ``count`` finite ones, or a usage error naming ``option``."""
    parts = [p for p in text.replace(" ", "").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise typer.BadParameter(
            f"expected {count} comma-separated numbers, got {text!r}", param_hint=option
        ) from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise typer.BadParameter(
            f"expected {count} finite comma-separated numbers, got {text!r}", param_hint=option
        )
    return values


def parse_quaternion(text: str, option: str) -> list[float]:
    """A unit quaternion ``w,x,y,z`` (norm within 1e-6 of 1, then normalised) or a usage error."""
    q = parse_floats(text, 4, option)
    n = math.sqrt(sum(v * v for v in q))
    if abs(n - 1.0) > 1e-6:
        raise typer.BadParameter(
            f"expected a unit quaternion w,x,y,z, got norm {n:.6g}", param_hint=option
        )
    return [v / n for v in q]


def paragraphs(text: str) -> str:
    """Help text kept wrapped in the source: join each prose paragraph into one line (typer
    re-wraps to the terminal) and keep indented example lines as they are."""
    out = []
    for para in text.strip().split("\n\n"):
        if para.startswith("  "):
            out.append("\b\n" + para)  # click's mark: print this paragraph as it is
        else:
            out.append(" ".join(line.strip() for line in para.splitlines()))
    return "\n\n".join(out) + "\n"


Topic = Annotated[
    str | None,
    typer.Option(help="Topic to read (may be left out when the file has one orientation topic)."),
]
Frame = Annotated[
    str | None, typer.Option(help="TF child frame whose orientation to read.", metavar="CHILD")
]
Parent = Annotated[
    str | None,
    typer.Option(help="TF parent frame (default: the root above --frame).", metavar="PARENT"),
]
Start = Annotated[
    float | None,
    typer.Option("--start", help="Crop: seconds from the recording's first sample.", min=0.0),
]
End = Annotated[
    float | None, typer.Option("--end", help="Crop: seconds from the recording's first sample.")
]


class TimeSource(str, Enum):
    header = "header"
    log = "log"


class InputFormat(str, Enum):
    auto = "auto"
    csv = "csv"
    tum = "tum"
    euroc = "euroc"
    bag = "bag"
    mcap = "mcap"


Time = Annotated[
    TimeSource, typer.Option(help="Message header stamps, or the bag's log (receive) time.")
]
FormatOption = Annotated[InputFormat, typer.Option("--format", help="Input format.")]
