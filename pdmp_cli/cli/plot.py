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
from pdmp phase --oscillator (t,phase,frequency_hz) is drawn as frequency over time.

Examples:

  pdmp plot model.json --demo demo.csv -o fig.png

  pdmp generate model.json --cycles 3 --start 1,0,0,0 | pdmp plot - -o convergence.svg
"""
)


@with_options(READ_OPTIONS)
def plot_command(
    source: Annotated[
        str, typer.Argument(help="Model JSON or trajectory CSV, or - for stdin.", metavar="INPUT")
    ],
    output_path: Annotated[
        str, typer.Option("--output", "-o", help="Figure file (.png, .svg, .pdf).", metavar="FIG")
    ],
    demo: Annotated[
        str | None,
        typer.Option(help="Demonstration drawn dashed (any input pdmp fit reads).", metavar="DEMO"),
    ] = None,
    model: Annotated[
        str | None,
        typer.Option(
            help="The model of a many-rollout file (its limit cycle is the reference).",
            metavar="MODEL",
        ),
    ] = None,
    cycles: Annotated[
        float | None,
        typer.Option(
            help="Cycles generated from a model (default: the demo's span, else 2).", min=0.0
        ),
    ] = None,
    *,
    read: dict,
) -> None:
    from pathlib import Path

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.plot import FORMATS, Series, orientation_figure, save_figure
    from pdmp_cli.io.tabular import (
        display_name,
        looks_like_json,
        read_bytes,
        read_samples,
    )

    output.refuse_overwrite(output_path, source, demo, model)
    if Path(output_path).suffix.lower().lstrip(".") not in FORMATS:
        raise typer.BadParameter(
            f"expected a .png, .svg or .pdf file name, got {output_path!r}", param_hint="--output"
        )
    if cycles is not None and cycles <= 0:
        raise typer.BadParameter(f"expected a positive number, got {cycles}", param_hint="--cycles")
    demo_series = None
    if demo is not None:
        from pdmp_cli.cli.readers import load, read_options

        traj = load(demo, read_options(**read))
        demo_series = Series("demonstration", traj.t_s, traj.q_wxyz, p_xyz=traj.p_xyz)
    name = display_name(source)
    data = read_bytes(source)
    if looks_like_json(data):
        est = model_json.estimator_from_model(model_json.loads(data, name))
        if cycles is not None:
            length = cycles * est.period_
        elif demo_series is not None:
            length = demo_series.t_s[-1] + 1.0 / est.rate_hz_
        else:
            length = 2.0 * est.period_
        n = max(2, round(length * est.rate_hz_))
        roll = est.rollout(n_samples=n, dt=1.0 / est.rate_hz_)
        repro = Series(f"{est.method.upper()}-DMP", roll.t_s, roll.q_wxyz, roll.omega, roll.p_xyz)
        title = f"{name}: {est.method.upper()}-DMP, period {est.period_:.4g} s"
    elif data.split(b"\n", 1)[0].startswith(b"rollout,"):
        _plot_convergence(name, data, model, output_path)
        return
    elif data.split(b"\n", 1)[0].strip() == b"t,phase,frequency_hz":
        import numpy as np

        from pdmp_cli.io.plot import frequency_figure

        try:
            table = np.loadtxt(data.decode().splitlines()[1:], delimiter=",", ndmin=2)
        except ValueError as exc:
            raise InputError(f"{name}: cannot read the phase track: {exc}") from None
        if table.shape[0] < 2 or table.shape[1] != 3:
            raise InputError(f"{name}: expected rows t,phase,frequency_hz, got {table.shape}")
        save_figure(frequency_figure(table[:, 0], table[:, 2], title=name), output_path)
        output.info(f"wrote {output_path}")
        return
    else:
        raw = read_samples(source, columns=read["columns"], data=data)
        t = raw.t
        t_s = (t - t[0]).astype(float) * (1e-9 if t.dtype.kind in "iu" else 1.0)
        if len(t_s) < 2:
            raise InputError(f"{name}: expected at least 2 samples to plot, got {len(t_s)}")
        repro = Series("trajectory", t_s, raw.q_wxyz)
        title = name
    save_figure(orientation_figure(repro, demo_series, title=title), output_path)
    output.info(f"wrote {output_path}")


def _plot_convergence(name: str, data: bytes, model: str | None, output_path: str) -> None:
    """Distance of every rollout of a ``generate --starts`` file to the model's limit cycle."""
    import numpy as np

    from pdmp_cli.core import quaternion as quat
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.plot import convergence_figure, save_figure
    from pdmp_cli.io.tabular import read_bytes

    if model is None:
        raise InputError(f"{name}: a many-rollout file needs --model MODEL (its limit cycle)")
    est = model_json.estimator_from_model(model_json.loads(read_bytes(model), model))
    try:
        table = np.loadtxt(data.decode().splitlines()[1:], delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{name}: cannot read the rollouts: {exc}") from None
    ids = table[:, 0].astype(int)
    first = table[ids == ids[0]]
    t = first[:, 1]
    if len(t) < 2:
        raise InputError(f"{name}: expected at least 2 samples per rollout")
    dt = float(t[1] - t[0])
    cycle = est.rollout(n_samples=len(t), dt=dt).q_wxyz
    distances, labels = [], []
    for r in np.unique(ids):
        rows = table[ids == r]
        if len(rows) != len(t):
            raise InputError(f"{name}: rollout {r} has {len(rows)} rows, expected {len(t)}")
        distances.append(quat.geodesic_distance(rows[:, 2:6], cycle))
        labels.append(f"rollout {r}")
    save_figure(convergence_figure(t, distances, labels, title=name), output_path)
    output.info(f"wrote {output_path} ({len(labels)} rollouts)")
