"""CSV trajectories in and out.

Reading finds the columns by header name (case-insensitive, units in brackets ignored): a time
column (``t``, ``time``, ``time_s``, ``timestamp``, ... in seconds; ``t_ns``, ``timestamp [ns]``
... in nanoseconds) and one complete quaternion family ``<prefix>w, <prefix>x, <prefix>y,
<prefix>z`` in any order (``qw..qz``, ``w..z``, ``orientation.w..``, ``q_RS_w [] ..``). The
quaternion leaves this module as ``[w, x, y, z]``; times as given (int64 ns or float s) until
the trajectory subtracts.

The package is split by job: :mod:`.files` (bytes within a bound, stdin, display names),
:mod:`.timeunits` (time columns and units), :mod:`.columns` (which columns hold what),
:mod:`.plan` (a file's reading plan), :mod:`.parse` (the parsers), :mod:`.tum` (TUM files) and
:mod:`.write` (CSV and TUM out). The names below are its interface.
"""

from __future__ import annotations

from pdmp_cli.io.tabular.columns import is_data_row, is_number, normalise_name
from pdmp_cli.io.tabular.files import (
    CONFIG_MAX_BYTES,
    MODEL_MAX_BYTES,
    display_name,
    looks_like_json,
    read_bytes,
    reading,
    stdin_bytes,
)
from pdmp_cli.io.tabular.parse import (
    SMALL_CSV_BYTES,
    read_sample_chunks,
    read_samples,
    read_starts,
    read_table,
    read_text_trajectory,
)
from pdmp_cli.io.tabular.plan import RawSamples, csv_plan, echo_layout_for
from pdmp_cli.io.tabular.timeunits import (
    TIME_UNITS,
    WRAPPING_TICKS,
    epoch_note,
    guess_time_unit,
    likely_unit,
    time_unit_of,
)
from pdmp_cli.io.tabular.write import (
    csv_piece,
    rollout_csv_bytes,
    rollouts_csv_bytes,
    trajectory_csv_bytes,
    tum_piece,
)

__all__ = [
    "CONFIG_MAX_BYTES",
    "MODEL_MAX_BYTES",
    "SMALL_CSV_BYTES",
    "TIME_UNITS",
    "WRAPPING_TICKS",
    "RawSamples",
    "csv_piece",
    "csv_plan",
    "display_name",
    "echo_layout_for",
    "epoch_note",
    "guess_time_unit",
    "is_data_row",
    "is_number",
    "likely_unit",
    "looks_like_json",
    "normalise_name",
    "read_bytes",
    "read_sample_chunks",
    "read_samples",
    "read_starts",
    "read_table",
    "read_text_trajectory",
    "reading",
    "rollout_csv_bytes",
    "rollouts_csv_bytes",
    "stdin_bytes",
    "time_unit_of",
    "trajectory_csv_bytes",
    "tum_piece",
]
