"""``pdmp ingest`` and ``pdmp inspect``: recordings in, the canonical trajectory CSV out."""

from __future__ import annotations

from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import (
    DEFAULT_DISTRO,
    READ_OPTIONS,
    Columns,
    FormatOption,
    InputFormat,
    Output,
    RosDistroOption,
    TimeUnitOption,
    paragraphs,
    with_options,
)
from pdmp_cli.cli.ros2_in import Domain

INGEST_HELP = paragraphs(
    """Read an orientation stream from a bag, MCAP or text file into the canonical CSV.

Inputs: ROS1 bags, ROS2 bags (folder, .db3 or .mcap), MCAP files (ros2 or JSON/Foxglove), and
CSV/TUM/EuRoC/rostopic text files. Output: t,qw,qx,qy,qz (plus x,y,z where the source has a
position), t in seconds from the first kept sample, rows sign-continuous.

Header stamps are used by default (--time log takes the bag's receive time); --start/--end crop in
seconds from the recording's first sample.

Examples:

  pdmp ingest wiping.mcap --topic /ee_pose -o demo.csv

  pdmp ingest walk.bag --topic /imu/data --start 10 --end 40 -o walk.csv

  pdmp ingest run.bag --frame base_link --parent odom -o base.csv

  cat rec.mcap | pdmp ingest - | pdmp fit - --period 1.2
"""
)

INSPECT_HELP = paragraphs(
    """List the topics of a recording and which ones pdmp can read.

For every topic: message type, count, duration, mean rate, whether pdmp can take an orientation
from it, and the parent->child frame pairs of TF topics. For a text file: samples and span.
With --ros2 and no FILE: the live ROS 2 topics of the domain (what DDS discovery reports within
--wait seconds): type, publishers, whether all offer reliable QoS, whether pdmp can take an
orientation from it (--ros2-in).

Examples:

  pdmp inspect run.bag

  pdmp inspect --ros2 --wait 3

  pdmp inspect rec.mcap --json | jq '.topics[] | select(.orientation)'
"""
)


@with_options(READ_OPTIONS)
def ingest_command(
    source: Annotated[
        str, typer.Argument(help="Recording or text file, or - for stdin.", metavar="FILE")
    ],
    output_path: Output = None,
    ros_distro: RosDistroOption = DEFAULT_DISTRO,
    *,
    read: dict,
) -> None:
    from pdmp_cli.cli.readers import load
    from pdmp_cli.io.export import write_trajectory

    output.refuse_overwrite(output_path, source)
    output.writer_for(output_path)  # an unknown suffix is refused before reading
    traj = load(source, read)
    write_trajectory(traj, output_path, emit_chunks=output.emit_chunks, ros_distro=ros_distro.value)
    for note in traj.notes:
        output.info(note)
    where = f" -> {output_path}" if output_path not in (None, "-") else ""
    pos = " with positions" if traj.p_xyz is not None else ""
    output.info(
        f"ingested {len(traj)} samples{pos}{where}: {traj.duration_s:.6g} s, "
        f"median step {traj.median_step_s * 1e3:.4g} ms"
    )


def inspect_command(
    source: Annotated[
        str | None,
        typer.Argument(help="Recording or text file, or - for stdin.", metavar="FILE"),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable JSON.")] = False,
    fmt: FormatOption = InputFormat.auto,
    columns: Columns = None,
    time_unit: TimeUnitOption = None,
    ros2: Annotated[
        bool, typer.Option("--ros2", help="List the live ROS 2 topics (needs the ros2 extra).")
    ] = False,
    domain: Domain = None,
    wait: Annotated[
        float,
        typer.Option(help="With --ros2: seconds of discovery.", min=0.1, max=600.0, metavar="S"),
    ] = 2.0,
) -> None:
    import json

    from pdmp_cli.cli.readers import read_options
    from pdmp_cli.io.sources import inspect_source, open_source

    if ros2 or source is None:
        file_options = (("--format", fmt is not InputFormat.auto), ("--columns", columns),
                        ("--time-unit", time_unit))  # fmt: skip
        for flag, given in file_options if ros2 else ():
            if given:
                raise typer.BadParameter("applies to a FILE, not --ros2", param_hint=flag)
        report = _live_topics(ros2, source, domain, wait)
        if as_json:
            output.emit((json.dumps(report, indent=1) + "\n").encode(), None)
            return
        lines = [f"ROS 2 domain {report['domain']}: {len(report['topics'])} topic(s)"]
        lines += _live_lines(report)
        output.emit(("\n".join(output.printable(line) for line in lines) + "\n").encode(), None)
        return
    for flag, given in (("--domain", domain is not None), ("--wait", wait != 2.0)):
        if given:
            raise typer.BadParameter("applies to --ros2 (live topics)", param_hint=flag)
    opts = read_options(format=fmt, columns=columns, time_unit=time_unit)
    src = open_source(source, opts.format)
    try:
        report = inspect_source(src, opts)
    finally:
        src.cleanup()
    if "notes" in report:
        report["notes"] = [output.spelled(note) for note in report["notes"]]
    if as_json:
        output.emit((json.dumps(report, indent=1) + "\n").encode(), None)
        return
    lines = [f"{report['file']} ({report['format']})"]
    if report["format"] == "spd profile":
        lines += _profile_lines(report)
    elif "topics" not in report:
        lines += _table_lines(report)
    else:
        lines += _topic_lines(report)
    output.emit(("\n".join(output.printable(line) for line in lines) + "\n").encode(), None)


def _profile_lines(report: dict) -> list[str]:
    """``pdmp inspect`` of an SPD profile: its size, span, rate and the rows fit would refuse."""
    lines = []
    n = report["size"]
    lines.append(
        f"  {report['samples']} samples of {n} x {n} matrices, {report['duration_s']:.6g} s, "
        f"mean rate {report['rate_hz']:.4g} Hz, median step {report['median_step_s']:.6g} s"
    )
    for key, what in (
        ("incomplete_rows", "a missing or non-finite cell"),
        ("unordered_rows", "a time not after the previous row's"),
        ("asymmetric_rows", "a matrix that is not symmetric"),
        (
            "not_spd_rows",
            f"a matrix not positive definite or of condition number above "
            f"{report['max_condition']:.0e}",
        ),
    ):
        if report[key]:
            lines.append(
                f"  {report[key]} row(s) with {what}: refused by fit --method spd, or "
                "dropped with --drop-invalid"
            )
    lines.append(f"  fit it with: pdmp fit {report['file']} --method spd")
    return lines


def _table_lines(report: dict) -> list[str]:
    """``pdmp inspect`` of a text trajectory: samples, rate, rows refused, the columns read."""
    lines = []
    lines.append(
        f"  {report['samples']} samples, {report['duration_s']:.6g} s, mean rate "
        f"{report['rate_hz']:.4g} Hz, median step {report['median_step_s']:.6g} s "
        f"({report['median_rate_hz']:.4g} Hz: the rate models use), position: "
        f"{'yes' if report['position'] else 'no'}"
    )
    if report["incomplete_rows"]:
        lines.append(
            f"  {report['incomplete_rows']} row(s) with missing, NaN or infinite values: "
            "refused, or dropped with --drop-invalid"
        )
    if report["unordered_rows"]:
        lines.append(
            f"  {report['unordered_rows']} row(s) with a time not after the previous row's: "
            "refused, or dropped with --drop-invalid"
        )
    header = {0: f" ({report['layout']}, no header)", 1: ""}.get(
        report["header_rows"], f" (from {report['header_rows']} header rows)"
    )
    names = ", ".join(c.strip() for c in report["columns"])
    lines.append(f"  columns read{header}: {names}")
    lines.extend(f"  note: {note}" for note in report["notes"])
    return lines


def _topic_lines(report: dict) -> list[str]:
    """``pdmp inspect`` of a recording: a table of its topics, then their frames, mixed types
    and publishers."""
    lines = []
    rows = [("topic", "type", "count", "duration s", "rate Hz", "orientation")]
    for t in report["topics"]:
        rows.append(
            (
                t["topic"],
                t["type"],
                str(t["count"]),
                f"{t['duration_s']:.3f}",
                f"{t['rate_hz']:.2f}",
                "yes" if t["orientation"] else "no",
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
    for t in report["topics"]:
        for parent, child in t["tf_pairs"]:
            lines.append(f"  {t['topic']}: {parent} -> {child}")
        if len(t["message_types"]) > 1:
            lines.append(f"  {t['topic']}: mixed types {', '.join(t['message_types'])}")
        if len(t["publishers"]) > 1:
            nodes = ", ".join(f"{p['node']} ({p['count']})" for p in t["publishers"])
            lines.append(f"  {t['topic']}: {len(t['publishers'])} publishers: {nodes}")
    return lines


def _live_topics(ros2: bool, source: str | None, domain: int | None, wait: float) -> dict:
    """The report of ``--ros2``: every published ROS 2 topic of the domain."""
    from pdmp_cli.cli.ros2_in import TF
    from pdmp_cli.io import ros2 as dds
    from pdmp_cli.io.recordings import ORIENTATION_TYPES

    if not ros2:
        raise typer.BadParameter("give a file, or --ros2 for the live topics", param_hint="FILE")
    if source is not None:
        raise typer.BadParameter("lists live topics: give no FILE", param_hint="--ros2")
    try:
        dds.require()
    except dds.MissingExtra as exc:
        raise typer.BadParameter(str(exc), param_hint="--ros2") from None
    from pdmp_cli.io.ros2_topic import publications

    found = publications(domain, wait)
    return {
        "domain": dds.domain_id(domain),
        "topics": [
            {
                "topic": p.topic,
                "type": p.msgtype,
                "publishers": p.publishers,
                "reliable": p.reliable,
                "orientation": p.msgtype in ORIENTATION_TYPES or p.msgtype == TF,
            }
            for p in found.values()
        ],
    }


def _live_lines(report: dict) -> list[str]:
    rows = [("topic", "type", "publishers", "qos", "orientation")]
    for t in report["topics"]:
        rows.append((t["topic"], t["type"], str(t["publishers"]),
                     "reliable" if t["reliable"] else "best-effort",
                     "yes" if t["orientation"] else "no"))  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
