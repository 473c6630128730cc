"""Follow's row loop: the input's rows, checked and timed, through a follower, one state per
good row (the same loop for a file, a pipe and a live ROS 2 topic)."""

from __future__ import annotations

from pdmp_cli.cli import output
from pdmp_cli.cli.follow_io import ABSENT, _row_problem


class Stats:
    """What the loop counted; ``named``: the first dropped rows are named in a note each."""

    def __init__(self, *, named: bool = False) -> None:
        self.rows = 0
        self.dropped = 0
        self.gaps = 0
        self.named = named


MAX_SECONDS = 1e11
"""Largest time a stream without a unit may give in seconds (year 5138): anything larger is an
integer epoch in ms, us or ns read without its unit."""


MAX_GAP_NOTES = 10
"""Gaps announced one by one; later ones are counted in the summary."""


def follow_rows(follower, rows, stats: Stats, period_of, *, drop_invalid: bool):
    """The follower's state for each good row; a bad row is refused, or dropped and counted,
    and never changes how later rows are read. Times are seconds from the first good row
    (integer nanoseconds subtracted exactly). A row far ahead of the one before it (more than
    :data:`SUSPECT_CYCLES` periods, and a minute) waits for the next: if that one goes on from
    it, the gap was real; if it goes on from before it, that one stamp was bad."""
    import math

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.online.tuning import MAX_STEP_S, NORM_TOLERANCE
    from pdmp_cli.io.linestream import seconds_between
    from pdmp_cli.io.tabular import likely_unit

    origin = None
    last = -math.inf
    held = None  # (where, t, q): a row far ahead, waiting for the next to confirm it
    checked_unit = False

    def bad(where: str, problem: str) -> None:
        if not drop_invalid:
            raise InputError(f"{where}: {problem}; --drop-invalid skips such rows")
        stats.dropped += 1
        if stats.named and stats.dropped <= MAX_GAP_NOTES:
            more = "" if stats.dropped < MAX_GAP_NOTES else " (further ones are only counted)"
            output.info(f"{where}: {problem}; skipped{more}")

    def take(where: str, t: float, q, absent: bool = False):
        nonlocal last
        if stats.rows and t - last > period_of():
            stats.gaps += 1
            if stats.gaps <= MAX_GAP_NOTES:
                more = "" if stats.gaps < MAX_GAP_NOTES else " (further gaps are only counted)"
                output.info(
                    f"{where}: no input for {t - last:.6g} s, more than the rhythm's period "
                    f"({period_of():.6g} s); following again from here{more}"
                )
        stats.rows += 1
        last = t
        if hasattr(follower, "where"):
            follower.where = where
        try:
            return follower.step(t, q, absent=True) if absent else follower.step(t, q)
        except InputError as exc:
            raise exc.prefixed(f"{getattr(exc, 'located', None) or where}: ") from None

    def taken(where: str, t: float, q):
        """The states of a row: one, or (a learner still finding its period) those it held."""
        states = take(where, t, q)
        return states if isinstance(states, list) else (states,)

    for where, t_raw, q, problem in rows:
        if problem is ABSENT:
            if origin is not None and held is None and seconds_between(origin, t_raw) > last:
                yield take(where, seconds_between(origin, t_raw), q, absent=True)
            continue
        t = math.nan
        if problem is None:
            t = 0.0 if origin is None else seconds_between(origin, t_raw)
            if origin is None and not (isinstance(t_raw, int) or math.isfinite(t_raw)):
                t = math.nan
            if (
                held is not None
                and problem is None
                and _row_problem(t, q, held[1], MAX_STEP_S, NORM_TOLERANCE) is None
            ):
                yield from taken(*held)  # it goes on from the held row: the gap was real
                held = None
            elif held is not None:
                bad(
                    held[0],
                    f"time {held[1]!r} s jumps {held[1] - last:.6g} s ahead of the rows around "
                    f"it (the next, {where.rsplit(': ', 1)[-1]}, is at {t!r} s)",
                )
                held = None
            if (
                stats.rows == 1
                and not checked_unit
                and isinstance(t_raw, float)
                and math.isfinite(t)
                and t - last > MAX_STEP_S
            ):
                raise InputError(
                    f"{where}: the first two rows are {t - last:.6g} s apart: the times are not "
                    f"seconds; say their unit with --time-unit {likely_unit(t - last)} (or a "
                    "header such as t_ns)"
                )
            problem = _row_problem(t, q, last, MAX_STEP_S, NORM_TOLERANCE)
        if problem is not None:
            bad(where, problem)
            continue
        if origin is None:
            if isinstance(t_raw, float) and abs(t_raw) > MAX_SECONDS:
                raise InputError(
                    f"{where}: time {t_raw!r} without a unit is too large for seconds (an "
                    "integer epoch in ms, us or ns?); say it with --time-unit ms|us|ns or a "
                    "header such as t_ns"
                )
            origin = t_raw
        elif not checked_unit:
            checked_unit = True
            if isinstance(t_raw, float) and t - last >= 0.5:
                output.info(
                    f"read the times as seconds: rows {t - last:.6g} s apart; if they are "
                    f"another unit, pass --time-unit {likely_unit(t - last)}"
                )
        if stats.rows and t - last > max(SUSPECT_CYCLES * period_of(), SUSPECT_S):
            held = (where, t, q)
            continue
        yield from taken(where, t, q)
    if held is not None:  # the last row: nothing came to say otherwise
        yield from taken(*held)
    finish = getattr(follower, "finish", None)
    if finish is not None and stats.rows:
        finish()


SUSPECT_CYCLES = 10.0
SUSPECT_S = 60.0
"""A row more than this many periods and seconds after the previous one waits for the next."""
