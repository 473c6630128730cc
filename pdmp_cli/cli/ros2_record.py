"""``pdmp fit --ros2-in``: a live topic recorded to an MCAP file (ros2 profile, CDR, the type's
definition as its schema), which the fit then reads as it reads any recording: a model fitted
live is the model of the same messages in a bag."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Annotated

import typer

from pdmp_cli.cli import output

MAX_DURATION_S = 86_400.0
"""Longest recording ``--duration`` asks for (a day)."""
MAX_MESSAGES = 20_000_000
"""Most messages one recording keeps (the fit reads them whole)."""
PROGRESS_S = 10.0
"""A progress note this often while recording."""

Duration = Annotated[
    float | None,
    typer.Option(
        "--duration",
        help="With --ros2-in: record this many seconds from the first message (default: until "
        "Ctrl-C), then fit.",
        min=0.001,
        max=MAX_DURATION_S,
        metavar="S",
    ),
]
Record = Annotated[
    str | None,
    typer.Option(
        "--record",
        help="With --ros2-in: keep what was heard as this MCAP file (readable by pdmp, ros2 "
        "bag, Foxglove).",
        metavar="FILE.mcap",
    ),
]


def _check_options(ros2: dict, duration, record: str | None, demos: list[str]) -> None:
    """Usage errors of the live options, before anything is opened."""
    import os

    if ros2["topic"] is None:
        for value, flag in ((duration, "--duration"), (record, "--record")):
            if value is not None:
                raise typer.BadParameter(
                    "records a live topic: give --ros2-in TOPIC", param_hint=flag
                )
        return
    if demos:
        raise typer.BadParameter("give DEMO or --ros2-in, not both", param_hint="--ros2-in")
    if record is not None:
        if not record.lower().endswith(".mcap"):
            raise typer.BadParameter(
                f"expected a file name ending in .mcap, got {record!r}", param_hint="--record"
            )
        folder = os.path.dirname(os.path.abspath(record))
        if not os.path.isdir(folder):
            raise typer.BadParameter(f"folder {folder!r} does not exist", param_hint="--record")


def record_live(ros2: dict, read: dict, duration_s: float | None, path: str) -> int:
    """Record ``--ros2-in`` into ``path`` (atomically) for ``duration_s`` seconds from its first
    message, or until Ctrl-C or SIGTERM; messages that do not decode are counted, named and not
    recorded. Returns how many were recorded; none is refused."""
    from pdmp_cli.cli.ros2_in import TF, ending_signals, interrupted, open_topic, signal_name
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.atomic import write_atomic
    from pdmp_cli.io.messages import decode_poses, decode_transforms

    live, msgtype = open_topic(ros2, read)
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    deserialize = lambda data: store.deserialize_cdr(data, msgtype)  # noqa: E731
    topic = live.topic
    counts = {"kept": 0, "bad": 0}
    how = "until Ctrl-C" if duration_s is None else f"for {duration_s:g} s from its first message"
    output.info(f"recording {topic} ({msgtype}) {how}")

    def write(tmp: str) -> None:
        from mcap.writer import Writer

        with open(tmp, "wb") as fh, ending_signals() as asked:
            writer = Writer(fh)
            writer.start(profile="ros2", library="pdmp")
            schema = writer.register_schema(
                name=msgtype,
                encoding="ros2msg",
                data=store.generate_msgdef(msgtype, ros_version=2)[0].encode(),
            )
            channel = writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
            first = None
            next_note = time.monotonic() + PROGRESS_S
            while not asked:
                left = (
                    0.2
                    if first is None or duration_s is None
                    else (first + duration_s - time.monotonic())
                )
                batch = live.take(min(max(left, 0.0), 0.2))
                arrived = time.monotonic()
                if first is not None and duration_s is not None and arrived > first + duration_s:
                    break  # what arrived after the duration is not recorded
                if batch:
                    checked = (
                        decode_transforms(msgtype, batch, deserialize)
                        if msgtype == TF
                        else decode_poses(msgtype, [d for _, d in batch], deserialize)
                    )
                    for got, (source_ns, data) in zip(checked, batch, strict=True):
                        if isinstance(got, str):
                            counts["bad"] += 1
                            if counts["bad"] <= 10:
                                number = counts["kept"] + counts["bad"]
                                output.info(f"{topic}: message {number}: {got}; not recorded")
                            continue
                        first = arrived if first is None else first
                        writer.add_message(
                            channel,
                            log_time=source_ns,
                            data=data,
                            publish_time=source_ns,
                            sequence=counts["kept"],
                        )
                        counts["kept"] += 1
                    if counts["kept"] >= MAX_MESSAGES:
                        output.info(f"{MAX_MESSAGES} messages recorded, the most one fit reads")
                        break
                if first is not None and duration_s is not None:
                    if time.monotonic() - first >= duration_s:
                        break
                if time.monotonic() >= next_note:
                    next_note += PROGRESS_S
                    output.info(f"recorded {counts['kept']} message(s) of {topic}")
            if asked and counts["kept"] == 0:
                raise interrupted(asked[0])
            if asked:
                output.info(f"{signal_name(asked[0])}: the recording ends here")
            if counts["kept"] == 0:
                raise InputError(
                    f"{topic}: no message recorded ({live.publishers()} publisher(s) matched); "
                    "nothing to fit"
                )
            writer.finish()

    write_atomic(path, write)
    lost = live.lost()
    extra = "".join(
        f", {n} {what}"
        for n, what in ((counts["bad"], "bad, not recorded"), (lost, "lost in transport (DDS)"))
        if n
    )
    output.info(f"recorded {counts['kept']} message(s) of {topic}{extra}")
    return counts["kept"]


def check_fit(ros2, duration, record, demos, read, online) -> None:
    """Usage errors of ``--ros2-in`` and the options that come with it."""
    from pdmp_cli.cli.options import refuse_row_type
    from pdmp_cli.cli.ros2_in import refuse_with_topic, refuse_without_topic

    refuse_without_topic(ros2)
    _check_options(ros2, duration, record, demos)
    if ros2["topic"] is None:
        if not demos:
            raise typer.BadParameter("give a demonstration, or --ros2-in TOPIC", param_hint="DEMO")
        refuse_row_type(read)
        return
    refuse_with_topic(read, source_given=False)
    if online:
        raise typer.BadParameter(
            "learns from rows on stdin; --ros2-in records, then fits", param_hint="--online"
        )


@contextmanager
def recorded(ros2: dict, read: dict, duration, record):
    """The recording of ``--ros2-in`` (``--record``, else a temporary file removed after the
    fit) and the read options that take the topic out of it."""
    import shutil
    import tempfile

    from pdmp_cli.core.errors import PdmpError

    folder = label = None
    if record is None:
        folder = tempfile.mkdtemp(prefix="pdmp-ros2-")
        record = os.path.join(folder, "live.mcap")
        label = f"ROS 2 topic {ros2['topic']}"
    recorded_ok = False
    try:
        record_live(ros2, read, duration, record)
        recorded_ok = True
        if folder is None:
            output.wrote(record)
        yield record, {**read, "topic": ros2["topic"], "msg_type": None}, label
    except PdmpError as exc:
        if label is None or not recorded_ok:
            raise
        # The fit failed: what was heard is kept, to fit again with other options.
        kept, folder = record, None
        raise exc.replaced(record, f"{label} (recorded live)").prefixed(
            "", f"; what was heard is kept: pdmp fit {kept} --topic {ros2['topic']} ..."
        ) from None
    finally:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
