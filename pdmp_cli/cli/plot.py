"""``pdmp plot``: demonstration vs reproduction, like the paper's Fig. 3."""

from __future__ import annotations

from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import READ_OPTIONS, paragraphs, with_options

HELP = paragraphs(
    """Draw a model's reproduction (or any trajectory CSV) against a demonstration.

Panels: qw, qx, qy, qz (demonstration dashed, reproduction solid), angular velocity, angular
acceleration and | |q| - 1 |. The format follows the file name: .png, .svg or .pdf. A phase track
from pdmp phase --oscillator (t,phase,frequency_hz) is drawn as frequency over time; the output
of pdmp follow as the paper's Fig. 4 (the components followed, the demonstration dashed, and the
frequency).

An SPD model (pdmp fit --method spd) or SPD profile (t,k11,k12,...) is drawn as its matrix
entries, its eigenvalues over time (log scale), the affine-invariant error against --demo (an
SPD profile too), and for 3 x 3 (2 x 2) matrices the stiffness ellipsoids (ellipses) at phases
0, 1/4, 1/2 and 3/4 of the first cycle.

Examples:

  pdmp plot model.json --demo demo.csv -o fig.png

  pdmp generate model.json --cycles 3 --start 1,0,0,0 | pdmp plot - -o convergence.svg

  pdmp plot stiffness.json --demo sample_data/stiffness.csv -o stiffness.png
"""
)


Source = Annotated[
    str, typer.Argument(help="Model JSON or trajectory CSV, or - for stdin.", metavar="INPUT")
]
Figure = Annotated[
    str, typer.Option("--output", "-o", help="Figure file (.png, .svg, .pdf).", metavar="FIG")
]
Demo = Annotated[
    str | None,
    typer.Option(help="Demonstration drawn dashed (any input pdmp fit reads).", metavar="DEMO"),
]
ModelOption = Annotated[
    str | None,
    typer.Option(
        help="The model of a many-rollout file (its limit cycle is the reference).",
        metavar="MODEL",
    ),
]
Cycles = Annotated[
    float | None,
    typer.Option(
        help="Cycles generated from a model, more than 0 (default: the demo's span, else 2)."
    ),
]
Stiffness = Annotated[
    bool,
    typer.Option(
        "--stiffness",
        help="Draw the stiffness profile the model carries (its matrix columns in --demo).",
    ),
]


@with_options(READ_OPTIONS)
def plot_command(
    source: Source,
    output_path: Figure,
    demo: Demo = None,
    model: ModelOption = None,
    cycles: Cycles = None,
    stiffness: Stiffness = False,
    *,
    read: dict,
) -> None:
    from pathlib import Path

    from pdmp_cli.cli.readers import first_line
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.methods import MATRIX, METHODS
    from pdmp_cli.io import model_json
    from pdmp_cli.io.plot import FORMATS, Series
    from pdmp_cli.io.spd_table import is_spd_header
    from pdmp_cli.io.tabular import display_name, looks_like_json, read_bytes

    output.refuse_overwrite(output_path, source, demo, model)
    if Path(output_path).suffix.lower().lstrip(".") not in FORMATS:
        raise typer.BadParameter(
            f"expected a .png, .svg or .pdf file name, got {output_path!r}", param_hint="--output"
        )
    if cycles is not None and cycles <= 0:
        raise typer.BadParameter(f"expected a positive number, got {cycles}", param_hint="--cycles")
    if stiffness:
        _plot_carried(source, demo, cycles, output_path)
        return
    traj = demo_series = None
    demo_spd = demo is not None and is_spd_header(first_line(demo))
    if demo is not None and not demo_spd:
        from pdmp_cli.cli.readers import load

        traj = load(demo, read)
        demo_series = Series("demonstration", traj.t_s, traj.q_wxyz, p_xyz=traj.p_xyz)
    name = display_name(source)
    data = read_bytes(source, limit=1 << 32, what="model or trajectory to plot")
    header = data.split(b"\n", 1)[0].decode("utf-8", "replace").strip()
    model_file = model_json.loads(data, name) if looks_like_json(data) else None
    if (model_file is not None and METHODS[model_file.method].kind == MATRIX) or (
        model_file is None and is_spd_header(header)
    ):
        if demo is not None and not demo_spd:
            raise InputError(
                f"{demo}: expected an SPD profile (t,k11,k12,...) as the demonstration of "
                f"{name}, an SPD profile or model"
            )
        _plot_spd(name, data, model_file, demo if demo_spd else None, cycles, output_path)
        return
    if demo_spd:
        raise InputError(
            f"{demo}: an SPD profile (t,k11,...) is the demonstration of an spd model, not of "
            f"{name}"
        )
    if model_file is not None:
        _plot_model(name, model_file, traj, demo_series, cycles, output_path)
    elif header.startswith("rollout,"):
        _plot_convergence(name, data, model, output_path)
    elif header.startswith("t,phase,frequency_hz,qw,qx,qy,qz"):
        _plot_followed(name, data, header, demo_series, output_path)
    elif header == "t,phase,frequency_hz":
        _plot_phase_track(name, data, output_path)
    else:
        _plot_trajectory(name, source, data, read, demo_series, output_path)


def _plot_model(name: str, model_file, traj, demo_series, cycles, output_path: str) -> None:
    """A model's reproduction (over the demonstration's span, ``cycles``, else two cycles)
    against the demonstration's fitted window, with the cycle spread it was fitted with."""
    from pdmp_cli.io import model_json
    from pdmp_cli.io.plot import Series, orientation_figure, save_figure

    est = model_json.estimator_from_model(model_file)
    window = model_file.diagnostics.fit_window_s
    if demo_series is not None and window is not None:
        demo_series = _fitted_window(traj, window, name)
    if cycles is not None:
        n, dt = est.samples_for(cycles=cycles)
    elif demo_series is not None:
        n, dt = est.samples_for(duration=demo_series.t_s[-1] + 1.0 / est.rate_hz_)
    else:
        n, dt = est.samples_for(cycles=2.0)
    roll = est.rollout(n_samples=max(2, n), dt=dt)
    repro = Series(f"{est.method.upper()}-DMP", roll.t_s, roll.q_wxyz, roll.omega, roll.p_xyz)
    title = f"{name}: {est.method.upper()}-DMP, period {est.period_:.4g} s"
    if getattr(est, "stiffness_", None) is not None:
        output.info(
            f"{name} carries a stiffness profile; this figure draws the motion (--stiffness "
            "draws the profile)"
        )
    spread = model_file.diagnostics.cycle_spread_rms_rad
    figure = orientation_figure(repro, demo_series, title=title, spread_rad=spread)
    save_figure(figure, output_path)
    output.info(f"wrote {output_path}")


def _plot_followed(name: str, data: bytes, header: str, demo_series, output_path: str) -> None:
    """``pdmp follow``'s output: the followed orientation, the frequency played, lock."""
    from pdmp_cli.io.plot import Series, follow_figure, save_figure
    from pdmp_cli.io.tabular import read_table

    table = read_table(name, data, header, "followed run")
    names = header.split(",")
    q_at = names.index("qw")
    followed = Series("followed", table[:, 0], table[:, q_at : q_at + 4])
    locked = table[:, names.index("locked")] if "locked" in names else None
    figure = follow_figure(followed, table[:, 2], demo_series, title=name, locked=locked)
    save_figure(figure, output_path)
    output.info(f"wrote {output_path}")


def _plot_phase_track(name: str, data: bytes, output_path: str) -> None:
    """``pdmp phase --oscillator``'s track: the frequency over time."""
    from pdmp_cli.io.plot import frequency_figure, save_figure
    from pdmp_cli.io.tabular import read_table

    table = read_table(name, data, "t,phase,frequency_hz", "phase track")
    save_figure(frequency_figure(table[:, 0], table[:, 2], title=name), output_path)
    output.info(f"wrote {output_path}")


def _plot_trajectory(
    name: str, source: str, data: bytes, read: dict, demo_series, output_path: str
) -> None:
    """A trajectory file (a rollout, a recording's CSV) against the demonstration."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.plot import Series, orientation_figure, save_figure
    from pdmp_cli.io.tabular import read_samples

    raw = read_samples(source, columns=read["columns"], data=data)
    if len(raw.t) < 2:
        raise InputError(f"{name}: expected at least 2 samples to plot, got {len(raw.t)}")
    repro = Series("trajectory", raw.t_s, raw.q_wxyz)
    save_figure(orientation_figure(repro, demo_series, title=name), output_path)
    output.info(f"wrote {output_path}")


def _plot_spd(
    name: str, data: bytes, model_file, demo: str | None, cycles: float | None, output_path: str
) -> None:
    """An SPD model's reproduction, or an SPD profile, against an SPD demonstration."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.spd_plot import MatrixSeries, spd_figure
    from pdmp_cli.io.spd_table import read_spd

    demo_series = None if demo is None else _spd_demo_series(demo)
    if model_file is not None:
        est = model_json.estimator_from_model(model_file)
        _draw_spd_model(name, est, demo_series, cycles, output_path, "SPD-DMP")
        return
    if cycles is not None:
        raise typer.BadParameter(
            "applies to a model file, not to an SPD profile", param_hint="--cycles"
        )
    profile, _ = read_spd(name, data=data)
    if len(profile.t_s) < 2:
        raise InputError(f"{name}: expected at least 2 samples to plot, got {len(profile.t_s)}")
    repro = MatrixSeries("profile", profile.t_s - profile.t_s[0], profile.k)
    _save_spd(spd_figure(repro, demo_series, title=name), repro, output_path)


def _spd_demo_series(demo: str, origin: float = 0.0):
    """An SPD demonstration to draw, from ``origin`` (s from its first row, the model's phase
    0) on."""
    import numpy as np

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.spd_plot import MatrixSeries
    from pdmp_cli.io.spd_table import read_spd

    profile, _ = read_spd(demo)
    keep = profile.t_s >= origin - 1e-9
    if np.count_nonzero(keep) < 2:
        raise InputError(
            f"{demo}: expected at least 2 samples to draw, got {np.count_nonzero(keep)}"
        )
    return MatrixSeries("demonstration", profile.t_s[keep] - origin, profile.k[keep])


def _draw_spd_model(name, est, demo_series, cycles, output_path: str, label: str) -> None:
    """An SPD model's reproduction (``cycles``, else the demonstration's span, else 2 cycles)
    against an SPD demonstration."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.spd_plot import MatrixSeries, spd_figure

    if cycles is not None:
        roll = est.rollout(cycles=cycles)
    elif demo_series is not None:
        roll = est.rollout(duration=float(demo_series.t_s[-1]) + 1.0 / est.rate_hz_)
    else:
        roll = est.rollout(cycles=2.0)
    if len(roll.t_s) < 2:
        raise InputError(f"{name}: expected at least 2 samples to plot, got {len(roll.t_s)}")
    n = est.mean_.shape[0]
    if demo_series is not None and demo_series.k.shape[-1] != n:
        m = demo_series.k.shape[-1]
        raise InputError(
            f"the demonstration holds {m} x {m} matrices; {name} is a model of {n} x {n} ones"
        )
    repro = MatrixSeries(label, roll.t_s, roll.k)
    title = f"{name}: {label} {n} x {n}, period {est.period_:.4g} s"
    _save_spd(spd_figure(repro, demo_series, period_s=est.period_, title=title), repro, output_path)


def _save_spd(figure, repro, output_path: str) -> None:
    from pdmp_cli.io.plot import save_figure

    save_figure(figure, output_path)
    shapes = "" if repro.k.shape[-1] in (2, 3) else " (no ellipsoids above 3 x 3)"
    output.info(f"wrote {output_path}{shapes}")


def _plot_carried(source: str, demo: str | None, cycles: float | None, output_path: str) -> None:
    """``--stiffness``: the stiffness profile a model carries, against the matrix columns of
    ``demo`` (the demonstration it was fitted on)."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.tabular import MODEL_MAX_BYTES, display_name, looks_like_json, read_bytes

    name = display_name(source)
    data = read_bytes(source, limit=MODEL_MAX_BYTES, what="model file")
    if not looks_like_json(data):
        raise InputError(f"{name}: --stiffness draws a model's carried profile: expected a model")
    model_file = model_json.loads(data, name)
    est = model_json.estimator_from_model(model_file)
    carried = getattr(est, "stiffness_", None)
    if carried is None:
        raise InputError(
            f"{name}: carries no stiffness profile (fit a CSV with matrix columns k11..k33 "
            "beside the orientation)"
        )
    demo_series = None
    if demo is not None:
        # The model's phase 0 is the first sample of the motion it was fitted on: the
        # recording's first, or the first of the part the segment rule kept.
        window = model_file.diagnostics.fit_window_s
        demo_series = _spd_demo_series(demo, 0.0 if window is None else float(window[0]))
    _draw_spd_model(name, carried, demo_series, cycles, output_path, "carried stiffness")


def _fitted_window(traj, window: list[float], name: str):
    """The part of the demonstration a model was fitted on (its ``fit_window_s``, recording
    time), as the series to draw against the reproduction (both start at phase 0)."""
    from pdmp_cli.core.trajectory import crop
    from pdmp_cli.io.plot import Series

    first, last = traj.start_s, traj.start_s + traj.duration_s
    if window[0] < first - 1e-6 or window[1] > last + 1e-6:
        output.info(
            f"{name} was fitted on {window[0]:.6g}-{window[1]:.6g} s of its recording; the "
            f"demonstration spans {first:.6g}-{last:.6g} s, so it is drawn whole"
        )
        return Series("demonstration", traj.t_s, traj.q_wxyz, p_xyz=traj.p_xyz)
    part = crop(traj, window[0] - 1e-6, window[1] + 1e-6)
    output.info(
        f"{name} was fitted on {window[0]:.6g}-{window[1]:.6g} s of the recording (its steady "
        "rhythmic part): drawing that part of the demonstration"
    )
    return Series("demonstration (fitted part)", part.t_s, part.q_wxyz, p_xyz=part.p_xyz)


def _plot_convergence(name: str, data: bytes, model: str | None, output_path: str) -> None:
    """Distance of every rollout of a ``generate --starts`` file to the model's limit cycle."""
    from pdmp_cli.core.dmp.diagnostics import distances_to_cycle
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.plot import convergence_figure, save_figure
    from pdmp_cli.io.tabular import MODEL_MAX_BYTES, read_bytes, read_table

    if model is None:
        raise InputError(f"{name}: a many-rollout file needs --model MODEL (its limit cycle)")
    text = read_bytes(model, limit=MODEL_MAX_BYTES, what="model file")
    est = model_json.estimator_from_model(model_json.loads(text, model))
    header = data.split(b"\n", 1)[0].decode("utf-8", "replace").strip()
    table = read_table(name, data, header, "rollouts")
    try:
        t, distances, ids = distances_to_cycle(est, table[:, 0], table[:, 1], table[:, 2:6])
    except InputError as exc:
        raise exc.prefixed(f"{name}: ") from None
    labels = [f"rollout {r}" for r in ids]
    save_figure(convergence_figure(t, distances, labels, title=name), output_path)
    output.info(f"wrote {output_path} ({len(labels)} rollouts)")
