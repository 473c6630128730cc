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
    topic: Topic = None,
    frame: Frame = None,
    parent: Parent = None,
    start: Start = None,
    end: End = None,
    time: Time = TimeSource.header,
    fmt: FormatOption = InputFormat.auto,
) -> None:
    from pathlib import Path

    from pdmp_cli.cli.readers import load, read_options
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.qp import QpDmp
    from pdmp_cli.core.rmp import RmpDmp
    from pdmp_cli.io import model_json
    from pdmp_cli.io.config import FitConfig, load_config

    if (
        output_path not in (None, "-")
        and demo != "-"
        and Path(output_path).resolve() == Path(demo).resolve()
    ):
        raise InputError(f"{output_path}: the output would overwrite the input demonstration")
    cfg = load_config(config) if config else FitConfig()
    flags = {
        "method": method.value if method else None,
        "period": period,
        "n_basis": basis,
        "h": width,
        "alpha_z": alpha_z,
        "beta_z": beta_z,
        "amplitude": None if amplitude is None else _amplitude(amplitude),
        "regression": regression.value if regression else None,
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
    if chosen == "rmp":
        if "goal" in settings:
            raise InputError("--goal applies to --method qp; RMP-DMP uses --centre")
        estimator = RmpDmp(**settings)
    else:
        if "centre" in settings:
            raise InputError("--centre applies to --method rmp; QP-DMP uses --goal")
        estimator = QpDmp(**settings)
    estimator.resolved_hyperparameters()  # refuse bad values before reading the data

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
    name = source.name
    try:
        sample_phase = None
        if phase is PhaseChoice.oscillator:
            sample_phase = _oscillator_phase(traj, fit_period)
        estimator.fit(traj, period=fit_period, phase=sample_phase)
    except InputError as exc:
        raise InputError(f"{name}: {exc}") from None
    report = estimator.fit_report_
    model = model_json.model_from_fit(estimator, report, input_name=name, sha256=source.sha256)
    output.emit(model_json.dumps(model).encode(), output_path)
    for note in report.notes:
        output.info(note)
    where = f" -> {output_path}" if output_path not in (None, "-") else ""
    output.info(
        f"fitted {chosen} model{where}: period {estimator.period_:.6g} s, "
        f"{report.samples} samples, "
        f"N={estimator.hp_['n_basis']}, training error max {report.max_error_rad:.3g} rad, "
        f"rms {report.rms_error_rad:.3g} rad"
    )


def _oscillator_phase(traj, period: float | None):  # numpy types stay lazy here
    """The adaptive oscillator's phase at every sample, started from the (estimated) period."""
    import numpy as np

    from pdmp_cli.core.phase import estimate_period, oscillator_phase
    from pdmp_cli.core.trajectory import resample_uniform

    grid = resample_uniform(traj)
    if period is None:
        period = estimate_period(grid.t_s, grid.q_wxyz).period_s
    track = oscillator_phase(grid.t_s, grid.q_wxyz, period_s=period)
    return np.interp(traj.t_s, grid.t_s, track.phase)


def _amplitude(text: str) -> float | list[float]:
    values = text.split(",")
    if len(values) == 1:
        return parse_floats(text, 1, "--amplitude")[0]
    return parse_floats(text, 3, "--amplitude")


def _goal(text: str) -> str | list[float]:
    if text in ("mean", "identity"):
        return text
    return parse_quaternion(text, "--goal")
