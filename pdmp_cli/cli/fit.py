"""``pdmp fit``: a demonstration in, a model file out."""

from __future__ import annotations

from enum import Enum
from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import (
    Columns,
    DropInvalid,
    End,
    FormatOption,
    Frame,
    InputFormat,
    Output,
    Parent,
    Start,
    Time,
    TimeSource,
    Topic,
    paragraphs,
    parse_floats,
    parse_quaternion,
)


class Method(str, Enum):
    rmp = "rmp"
    qp = "qp"


class RegressionChoice(str, Enum):
    lstsq = "lstsq"
    lwr = "lwr"


class CentreChoice(str, Enum):
    mean = "mean"
    first = "first"


class LearnerChoice(str, Enum):
    batch = "batch"
    rls = "rls"


class PhaseChoice(str, Enum):
    time = "time"
    oscillator = "oscillator"


class IntegratorChoice(str, Enum):
    exact = "exact"
    rkmk4 = "rkmk4"
    euler = "euler"


HELP = paragraphs(
    """Learn a periodic DMP from a demonstration and write the model (JSON).

DEMO is anything pdmp ingest reads (CSV/TUM/EuRoC text, ROS1/ROS2 bags, MCAP), with the same
--topic/--frame/--start/--end options.

By default the demonstration is one closed cycle (period = span + one sample step); for a
recording of several cycles give --period. Columns are found by header name (t/time/timestamp
and qw,qx,qy,qz in any order, w,x,y,z, orientation.w, ...).

Examples:

  pdmp fit demo.csv -o model.json

  pdmp fit shaking.csv --method qp --period 0.8 --config configs/shaking.yaml -o shaking.json

  cat demo.csv | pdmp fit - | pdmp generate - --cycles 5

  pdmp fit rec.bag --topic /ee_pose --start 5 --end 35 --period 1.2 -o model.json

  ros2 topic echo --csv /ee_pose | pdmp fit - --online --checkpoint 10 --period 1.2 -o model.json
"""
)


def fit_command(
    demo: Annotated[
        str,
        typer.Argument(
            help="Demonstration (CSV, TUM, bag, MCAP, ...), or - for stdin.", metavar="DEMO"
        ),
    ],
    output_path: Output = None,
    method: Annotated[Method | None, typer.Option(help="RMP-DMP or QP-DMP (default: rmp).")] = None,
    config: Annotated[
        str | None, typer.Option(help="YAML hyperparameters (flags override it).", metavar="YAML")
    ] = None,
    period: Annotated[
        float | None,
        typer.Option(
            help="Period (s) of a multi-cycle demonstration (default: estimated, or one "
            "closed cycle)."
        ),
    ] = None,
    phase: Annotated[
        PhaseChoice,
        typer.Option(
            help="Phase of each sample: 2 pi t / period, or the adaptive oscillator's "
            "(for a demonstration whose speed drifts)."
        ),
    ] = PhaseChoice.time,
    basis: Annotated[int | None, typer.Option(help="Number of kernels N (default: 50).")] = None,
    width: Annotated[float | None, typer.Option(help="Kernel width h (default: 2.5 N).")] = None,
    alpha_z: Annotated[float | None, typer.Option(help="Damping gain (default: 48).")] = None,
    beta_z: Annotated[
        float | None, typer.Option(help="Stiffness gain (default: alpha_z/4).")
    ] = None,
    amplitude: Annotated[
        str | None, typer.Option(help="Amplitude r, one value or 3 per axis (default: 1).")
    ] = None,
    regression: Annotated[
        RegressionChoice | None, typer.Option(help="Weight fit (default: lstsq).")
    ] = None,
    ridge: Annotated[
        float | None, typer.Option(help="Ridge penalty of lstsq (default: 0).")
    ] = None,
    learner: Annotated[
        LearnerChoice | None,
        typer.Option(
            help="batch (--regression) or rls: recursive least squares over the samples "
            "in time order (Gams et al. 2009)."
        ),
    ] = None,
    forgetting: Annotated[
        float | None, typer.Option(help="Forgetting factor lambda of rls (default: 0.994).")
    ] = None,
    harmonics: Annotated[
        int | None, typer.Option(help="Fourier harmonics kept when smoothing (default: auto).")
    ] = None,
    centre: Annotated[
        CentreChoice | None, typer.Option(help="RMP tangent centre (default: mean).")
    ] = None,
    goal: Annotated[
        str | None,
        typer.Option(help="QP goal: mean, identity or w,x,y,z (default: mean).", metavar="GOAL"),
    ] = None,
    integrator: Annotated[
        IntegratorChoice | None,
        typer.Option(help="rmp: exact|euler, qp: rkmk4|euler (default: exact / rkmk4)."),
    ] = None,
    substeps: Annotated[
        int | None, typer.Option(help="Integration steps per output sample (default: auto).")
    ] = None,
    columns: Columns = None,
    drop_invalid: DropInvalid = False,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Fit a demonstration pdmp would refuse as beyond the "
            "methods' reach (e.g. full revolutions), with a warning.",
        ),
    ] = False,
    orientation_only: Annotated[
        bool,
        typer.Option(
            "--orientation-only", help="Ignore positions in the demonstration (no pose model)."
        ),
    ] = False,
    online: Annotated[
        bool,
        typer.Option(
            "--online",
            help="Read CSV rows as they arrive (a live pipeline) and fit "
            "at the end, or every --checkpoint seconds of data.",
        ),
    ] = False,
    checkpoint: Annotated[
        float | None,
        typer.Option(
            help="With --online: rewrite MODEL (atomically) every S seconds of data.", metavar="S"
        ),
    ] = None,
    topic: Topic = None,
    frame: Frame = None,
    parent: Parent = None,
    start: Start = None,
    end: End = None,
    time: Time = TimeSource.header,
    fmt: FormatOption = InputFormat.auto,
) -> None:

    from pdmp_cli.cli.readers import load, read_options
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.qp import QpDmp
    from pdmp_cli.core.rmp import RmpDmp
    from pdmp_cli.io import model_json
    from pdmp_cli.io.config import FitConfig, load_config

    output.refuse_overwrite(output_path, demo, config)
    cfg = load_config(config) if config else FitConfig()
    flags = {
        "method": method.value if method else None,
        "period": period,
        "n_basis": basis,
        "h": width,
        "alpha_z": alpha_z,
        "beta_z": beta_z,
        "amplitude": None if amplitude is None else _amplitude(amplitude),
        "regression": _regression(regression, learner),
        "forgetting": forgetting,
        "ridge": ridge,
        "harmonics": harmonics,
        "centre": centre.value if centre else None,
        "goal": None if goal is None else _goal(goal),
        "integrator": integrator.value if integrator else None,
        "substeps": substeps,
    }
    settings = cfg.model_dump(exclude_none=True) | {k: v for k, v in flags.items() if v is not None}
    chosen = settings.pop("method", "rmp")
    fit_period = settings.pop("period", None)
    if chosen == "rmp" and "goal" in settings:
        raise InputError("--goal applies to --method qp; RMP-DMP uses --centre")
    if chosen == "qp" and "centre" in settings:
        raise InputError("--centre applies to --method rmp; QP-DMP uses --goal")
    cls = RmpDmp if chosen == "rmp" else QpDmp
    try:  # refuse bad values before reading the data; config values were checked on load
        cls(**settings).resolved_hyperparameters()
    except InputError as exc:
        raise typer.BadParameter(str(exc)) from None

    def fit_and_write(traj, name: str, sha256: str) -> None:
        estimator = cls(**settings)
        try:
            sample_phase = None
            replay_period = fit_period
            if phase is PhaseChoice.oscillator:
                sample_phase, replay_period = _oscillator_phase(traj, fit_period)
            estimator.fit(
                traj,
                period=replay_period,
                phase=sample_phase,
                position=not orientation_only,
                force=force,
            )
        except InputError as exc:
            raise InputError(f"{name}: {exc}") from None
        report = estimator.fit_report_
        model = model_json.model_from_fit(estimator, report, input_name=name, sha256=sha256)
        output.emit(model_json.dumps(model).encode(), output_path)
        for note in report.notes:
            output.info(note)
        where = f" -> {output_path}" if output_path not in (None, "-") else ""
        pose = ""
        if report.position_max_error_m is not None:
            pose = (
                f"; position max {report.position_max_error_m:.3g} m, "
                f"rms {report.position_rms_error_m:.3g} m"
            )
        output.info(
            f"fitted {chosen} model{where}: period {estimator.period_:.6g} s, "
            f"{report.samples} samples, "
            f"N={estimator.hp_['n_basis']}, training error max {report.max_error_rad:.3g} rad, "
            f"rms {report.rms_error_rad:.3g} rad{pose}"
        )

    if online:
        _fit_online(
            demo,
            fit_and_write,
            checkpoint=checkpoint,
            output_path=output_path,
            columns=columns,
            drop_invalid=drop_invalid,
        )
        return
    opts = read_options(
        topic=topic,
        frame=frame,
        parent=parent,
        time=time,
        start_s=start,
        end_s=end,
        drop_invalid=drop_invalid,
        format=fmt,
        columns=columns,
    )
    traj, source = load(demo, opts)
    fit_and_write(traj, source.name, source.sha256)


def _fit_online(
    demo: str,
    fit_and_write,
    *,
    checkpoint: float | None,
    output_path: str | None,
    columns: str | None,
    drop_invalid: bool,
) -> None:
    """Fit on CSV rows as they arrive: at every checkpoint of data time, and at the end."""
    import hashlib
    import io
    import sys

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.trajectory import trajectory_from_samples
    from pdmp_cli.io.linestream import iter_snapshots
    from pdmp_cli.io.tabular import display_name

    if checkpoint is not None and output_path in (None, "-"):
        raise typer.BadParameter(
            "--checkpoint writes a model file: give -o MODEL", param_hint="--checkpoint"
        )
    if checkpoint is not None and checkpoint <= 0:
        raise typer.BadParameter(
            f"expected a positive number of seconds, got {checkpoint}", param_hint="--checkpoint"
        )
    name = display_name(demo)
    try:
        stream = (
            io.TextIOWrapper(sys.stdin.buffer, encoding="utf-8", errors="replace")
            if demo == "-"
            else open(demo, encoding="utf-8", errors="replace")
        )
    except OSError as exc:
        raise InputError(f"{name}: cannot read: {exc.strerror}") from None
    with stream:
        for snap in iter_snapshots(stream, name, checkpoint_s=checkpoint, columns=columns):
            try:
                traj = trajectory_from_samples(
                    snap.t, snap.q_wxyz, drop_invalid=drop_invalid, row_offset=snap.lines
                )
                digest = hashlib.sha256(snap.t.tobytes() + snap.q_wxyz.tobytes()).hexdigest()
                fit_and_write(traj, name, digest)
            except InputError as exc:
                if snap.final:
                    raise InputError(
                        f"{name}: {exc}" if not str(exc).startswith(name) else str(exc)
                    ) from None
                output.info(f"checkpoint at {len(snap.t)} rows skipped: {exc}")


def _oscillator_phase(traj, period: float | None):  # numpy types stay lazy here
    """The adaptive oscillator's phase at every sample, started from the (estimated) period,
    and the period it settled on."""
    import numpy as np

    from pdmp_cli.core.phase import estimate_period, oscillator_phase
    from pdmp_cli.core.trajectory import resample_uniform

    grid = resample_uniform(traj)
    if period is None:
        period = estimate_period(grid.t_s, grid.q_wxyz).period_s
    track = oscillator_phase(grid.t_s, grid.q_wxyz, period_s=period)
    # Replay at the frequency the oscillator settled on (its second half), not the record's mean.
    settled = 2.0 * np.pi / float(np.mean(track.omega[len(track.omega) // 2 :]))
    return np.interp(traj.t_s, grid.t_s, track.phase), settled


def _regression(regression: RegressionChoice | None, learner: LearnerChoice | None) -> str | None:
    if learner is LearnerChoice.rls:
        if regression is not None:
            raise typer.BadParameter(
                "--regression applies to --learner batch", param_hint="--learner"
            )
        return "rls"
    return regression.value if regression else None


def _amplitude(text: str) -> float | list[float]:
    values = text.split(",")
    if len(values) == 1:
        return parse_floats(text, 1, "--amplitude")[0]
    return parse_floats(text, 3, "--amplitude")


def _goal(text: str) -> str | list[float]:
    if text in ("mean", "identity"):
        return text
    return parse_quaternion(text, "--goal")
