"""Options shared by several commands, declared once."""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Annotated, Any

import typer

from pdmp_cli.io.formats import DEFAULT_ROS2_DISTRO, INPUT_FORMATS, ROS2_DISTROS

if TYPE_CHECKING:
    from pdmp_cli.core.schema import Param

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
    typer.Option(
        help="TF parent frame (default: the root above --frame); for a pose topic, keep the "
        "messages whose header.frame_id is PARENT.",
        metavar="PARENT",
    ),
]
_CROP = (
    "seconds from the recording's first sample or message, counted whether or not "
    "--drop-invalid drops it."
)
Start = Annotated[float | None, typer.Option("--start", help="Crop from here: " + _CROP, min=0.0)]
End = Annotated[float | None, typer.Option("--end", help="Crop to here: " + _CROP)]


class TimeSource(str, Enum):
    header = "header"
    log = "log"


InputFormat = Enum(  # type: ignore[misc]
    "InputFormat", {name: name for name in INPUT_FORMATS}, type=str
)
"""``--format`` choices: ``auto`` and the readers of :data:`pdmp_cli.io.formats.READERS`."""


Time = Annotated[
    TimeSource, typer.Option(help="Message header stamps, or the bag's log (receive) time.")
]


class TimeUnit(str, Enum):
    s = "s"
    ms = "ms"
    us = "us"
    ns = "ns"


TimeUnitOption = Annotated[
    TimeUnit | None,
    typer.Option(
        "--time-unit",
        help="Unit of a text file's time column (default: its header's, e.g. 'time [ms]' or "
        "t_ns; else float values are seconds and integers an epoch between 2000 and 2100).",
    ),
]


def _check_msg_type(value: str | None) -> str | None:
    """A usage error for a type whose rows pdmp cannot lay out (checked before any reading)."""
    if value is None:
        return None
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.rostext import echo_layout, normalise_msgtype

    if normalise_msgtype(value) == "tf2_msgs/msg/TFMessage":
        return value  # a live topic's type (--ros2-in); text rows: refuse_row_type
    try:
        echo_layout(value)
    except InputError as exc:
        raise typer.BadParameter(str(exc), param_hint="--msg-type") from None
    return value


def refuse_row_type(read: dict) -> None:
    """A usage error for a ``--msg-type`` that text rows cannot have (TF: no fixed layout),
    given to a command reading rows rather than ``--ros2-in``."""
    if read.get("msg_type") is None:
        return
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.rostext import echo_layout

    try:
        echo_layout(read["msg_type"])
    except InputError as exc:
        raise typer.BadParameter(str(exc), param_hint="--msg-type") from None


RosDistro = Enum(  # type: ignore[misc]
    "RosDistro", {name: name for name in ROS2_DISTROS}, type=str
)
"""``--ros-distro`` choices: :data:`pdmp_cli.io.formats.ROS2_DISTROS`."""

DEFAULT_DISTRO = RosDistro(DEFAULT_ROS2_DISTRO)

RosDistroOption = Annotated[
    RosDistro,
    typer.Option(
        "--ros-distro",
        help="ROS 2 distribution an exported ROS 2 bag folder or MCAP file must open in "
        "(humble and iron read rosbag2 metadata version 8, jazzy and later 9); the default opens "
        "in every supported one.",
    ),
]

MsgTypeOption = Annotated[
    str | None,
    typer.Option(
        "--msg-type",
        callback=_check_msg_type,
        help="Headerless text rows are ros2 topic echo --csv of this message type (e.g. "
        "geometry_msgs/msg/PoseStamped, sensor_msgs/msg/Imu, nav_msgs/msg/Odometry; ROS 1 names "
        "too); the layout comes from the type's definition. With --ros2-in: the topic's type "
        "(tf2_msgs/msg/TFMessage too).",
        metavar="TYPE",
    ),
]
FormatOption = Annotated[
    InputFormat,
    typer.Option(
        "--format",
        help="Input format (auto: detected from the name and the first bytes): "
        + ", ".join(INPUT_FORMATS[1:])
        + ".",
    ),
]


# -- option groups: options declared once, given to every command that takes them -----------------
@dataclass(frozen=True)
class OptionGroup:
    """Options a command receives as one keyword argument.

    ``params`` are added to the command's signature (typer reads them like hand-written ones);
    ``collect`` turns their values, by parameter name, into what the command gets as
    ``keyword``.
    """

    keyword: str
    params: tuple[inspect.Parameter, ...]
    collect: Callable[[dict[str, Any]], Any]


def with_options(*groups: OptionGroup) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Give a command the options of ``groups`` (each collected into its ``keyword``)."""

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        signature = inspect.signature(command, eval_str=True)
        taken = {g.keyword for g in groups}
        own = [p for name, p in signature.parameters.items() if name not in taken]
        added = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for g in groups for p in g.params]
        own = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own]

        @functools.wraps(command)
        def run(**kwargs: Any) -> Any:
            for g in groups:
                kwargs[g.keyword] = g.collect({p.name: kwargs.pop(p.name) for p in g.params})
            return command(**kwargs)

        params = [*own, *added]
        run.__signature__ = signature.replace(parameters=params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        del run.__wrapped__  # typer and inspect read the signature above, not the command's
        return run

    return decorate


def keyword_option(name: str, annotation: Any, default: Any) -> inspect.Parameter:
    """A keyword-only parameter of an :class:`OptionGroup`."""
    return inspect.Parameter(
        name, inspect.Parameter.KEYWORD_ONLY, annotation=annotation, default=default
    )


def _read_collect(values: dict[str, Any]) -> dict[str, Any]:
    """The input options as keywords of :func:`pdmp_cli.api.read_trajectory`."""
    return {
        "topic": values["topic"],
        "frame": values["frame"],
        "parent": values["parent"],
        "time": values["time"].value,
        "start": values["start"],
        "end": values["end"],
        "drop_invalid": values["drop_invalid"],
        "format": values["fmt"].value,
        "columns": values["columns"],
        "time_unit": None if values["time_unit"] is None else values["time_unit"].value,
        "msg_type": values["msg_type"],
    }


READ_OPTIONS = OptionGroup(
    "read",
    (
        keyword_option("topic", Topic, None),
        keyword_option("frame", Frame, None),
        keyword_option("parent", Parent, None),
        keyword_option("start", Start, None),
        keyword_option("end", End, None),
        keyword_option("time", Time, TimeSource.header),
        keyword_option("fmt", FormatOption, InputFormat("auto")),
        keyword_option("columns", Columns, None),
        keyword_option("time_unit", TimeUnitOption, None),
        keyword_option("msg_type", MsgTypeOption, None),
        keyword_option("drop_invalid", DropInvalid, False),
    ),
    _read_collect,
)
"""How to take one orientation stream out of an input: every command that reads a
demonstration takes these (received as ``read``, the keywords of ``read_trajectory``)."""


RECORDING_ONLY = {
    "topic": "--topic",
    "frame": "--frame",
    "parent": "--parent",
    "start": "--start",
    "end": "--end",
    "time": "--time",
    "format": "--format",
}


def refuse_recording_options(read: dict, why: str) -> None:
    """A usage error naming the first of ``READ_OPTIONS`` given that a stream of CSV rows cannot
    honour (``--topic``, ``--start``, ...): ``why`` says what reads that way."""
    given = [
        flag
        for key, flag in RECORDING_ONLY.items()
        if read.get(key) not in (None, False, "auto", "header")
    ]
    if given:
        raise typer.BadParameter(why, param_hint=given[0])


def _schema_option(p: Param) -> inspect.Parameter:
    """The ``typer`` option of a schema entry (its flag, help and choices); a yes/no entry is a
    flag that turns its default over."""
    if p.kind == "bool":
        help_ = p.flag_help or p.help
        return keyword_option(p.name, Annotated[bool, typer.Option(p.flag, help=help_)], False)
    if p.kind == "choice":
        kind: Any = Enum(f"{p.name.title()}Choice", {c: c for c in p.choices}, type=str)
    else:
        kind = {"float": float, "int": int}.get(p.kind, str)
    metavar = p.metavar or ("TEXT" if kind is str else None)
    return keyword_option(
        p.name,
        Annotated[kind | None, typer.Option(p.flag, help=p.help_text(), metavar=metavar)],
        None,
    )


def schema_options(params: tuple[Param, ...], keyword: str = "settings") -> OptionGroup:
    """Options for a schema; the command receives the values given (checked, normalised; flags
    left out are absent), or a one-line usage error naming the flag."""
    from pdmp_cli.core.schema import ParameterError

    by_name = {p.name: p for p in params}

    def collect(values: dict[str, Any]) -> dict[str, Any]:
        out = {}
        for name, value in values.items():
            p = by_name[name]
            if p.kind == "bool":
                if value:
                    out[name] = not p.default
                continue
            if value is None:
                continue
            value = getattr(value, "value", value)
            try:
                out[name] = p.parse_text(value) if isinstance(value, str) else p.check(value)
            except ParameterError as exc:
                raise typer.BadParameter(exc.reason, param_hint=p.flag) from None
        return out

    return OptionGroup(keyword, tuple(_schema_option(p) for p in params), collect)
