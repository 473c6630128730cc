"""pdmp's Python API: what the command line does, for notebooks, scripts and ROS nodes.

::

    import pdmp_cli as pdmp
    demo = pdmp.read_trajectory("demo.bag", topic="/ee_pose")   # any input `pdmp fit` reads
    model = pdmp.fit(demo, method="qp", period=2.0)              # or pdmp.fit((t_s, q_wxyz), ...)
    out = model.rollout(cycles=3, rate=200.0, start=demo.q_wxyz[0])   # .t_s, .q_wxyz, .omega
    pdmp.save_model(model, "model.json"); same = pdmp.load_model("model.json")
    pdmp.write_trajectory(out, "replay.tum")                     # CSV, TUM, MCAP, bag, folder/

The ``pdmp`` commands are built on these functions. Quaternions are ``[w, x, y, z]``, times in
seconds. Every failure pdmp reports on purpose is a :class:`~pdmp_cli.core.errors.PdmpError`
(``InputError`` for bad data or values, ``ModelFormatError`` for bad model files).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Literal, cast, overload

from pdmp_cli.core.dmp.quaternion_dmp import PeriodicQuaternionDmp
from pdmp_cli.core.errors import option
from pdmp_cli.core.methods import DEFAULT_METHOD, MATRIX, METHODS, method_spec
from pdmp_cli.core.trajectory import Trajectory, as_trajectory

if TYPE_CHECKING:
    from pdmp_cli.core.dmp.estimator import Estimator
    from pdmp_cli.core.methods.spd import SpdDemo, SpdDmp
    from pdmp_cli.core.options import FitOptions

__all__ = ["fit", "load_model", "methods", "read_spd_profile", "read_trajectory", "save_model"]

PathLike = str | os.PathLike[str]
Demo = Trajectory | tuple | PathLike
"""An orientation demonstration: a :class:`Trajectory`, ``(t_s, q_wxyz[, p_xyz])`` or a path."""


def read_trajectory(
    source: PathLike,
    *,
    topic: str | None = None,
    frame: str | None = None,
    parent: str | None = None,
    start: float | None = None,
    end: float | None = None,
    time: Literal["header", "log"] = "header",
    drop_invalid: bool = False,
    format: str = "auto",
    columns: str | None = None,
    time_unit: Literal["s", "ms", "us", "ns"] | None = None,
    msg_type: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Read one orientation stream from any input pdmp reads.

    Parameters
    ----------
    source : path of a CSV/TUM/EuRoC text file, a ROS 1 bag, a ROS 2 bag (folder, ``.db3``,
        ``.mcap``) or an MCAP file; ``"-"`` for stdin
    topic, frame, parent : which stream (a topic; a TF child frame and its parent)
    start, end : crop, seconds from the recording's first sample
    time : header stamps or the bag's log (receive) time
    drop_invalid : drop bad rows instead of refusing the input
    format : ``"auto"`` or a name of :data:`pdmp_cli.io.formats.READERS`
    columns : ``"time,w,x,y,z"`` header names of a text file
    time_unit : the unit of a text file's time column (default: the header's, else float
        seconds, or an integer epoch in the unit that places it between 2000 and 2100)
    msg_type : headerless text rows are ``ros2 topic echo --csv`` of this type (e.g.
        ``"sensor_msgs/msg/Imu"``); a headerless file whose first row fits exactly one known
        stamped type is read so without it, with a note
    progress : called as ``progress(done, total)`` while a recording is read

    Returns
    -------
    Trajectory
        ``t_s`` seconds from the first kept sample, ``q_wxyz`` sign-continuous unit quaternions,
        ``p_xyz`` where the source has positions; ``source`` and ``sha256`` name where it came
        from (a model fitted on it records them).
    """
    from pdmp_cli.core import validate
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    if time_unit is not None:
        validate.choice(time_unit, ("s", "ms", "us", "ns"), "time_unit")
    validate.choice(time, ("header", "log"), "time")
    opts = ReadOptions(
        topic=topic,
        frame=frame,
        parent=parent,
        time=time,
        start_s=start,
        end_s=end,
        drop_invalid=drop_invalid,
        format=format,
        columns=columns,
        time_unit=time_unit,
        msg_type=msg_type,
    )
    src = open_source(os.fspath(source), opts.format)
    try:
        traj = load_trajectory(src, opts, progress)
    finally:
        src.cleanup()
    return replace(traj, source=src.name, sha256=src.sha256)


@overload
def fit(
    demo: SpdDemo | list[SpdDemo],
    *,
    method: str = ...,
    options: FitOptions | None = ...,
    stiffness: None = ...,
    **settings: Any,
) -> SpdDmp: ...


@overload
def fit(
    demo: Demo | list[Demo],
    *,
    method: str = ...,
    options: FitOptions | None = ...,
    stiffness: SpdDemo | None = ...,
    **settings: Any,
) -> PeriodicQuaternionDmp: ...


def fit(
    demo: Demo | list[Demo] | SpdDemo | list[SpdDemo],
    *,
    method: str = DEFAULT_METHOD,
    options: FitOptions | None = None,
    stiffness: SpdDemo | None = None,
    **settings: Any,
) -> PeriodicQuaternionDmp | SpdDmp:
    """Learn a periodic DMP from a demonstration, as ``pdmp fit`` does.

    Parameters
    ----------
    demo : a :class:`Trajectory`, arrays ``(t_s, q_wxyz)`` or ``(t_s, q_wxyz, p_xyz)``, or a
        path (read with :func:`read_trajectory`'s defaults); or a list of them: several
        demonstrations of one task, each with its own period (or ``period``) and steady part,
        phase-aligned to the first and fitted as one cycle
        (:func:`~pdmp_cli.core.dmp.combine.combine_demonstrations`; periods more than 5 % apart are
        refused); the model's provenance lists every input. An
        :class:`~pdmp_cli.core.methods.spd.SpdDemo` (or a list) for ``method="spd"``.
    method : a name of :data:`pdmp_cli.core.methods.METHODS` (``"rmp"``, ``"qp"``, ``"spd"``)
    options : a :class:`~pdmp_cli.core.options.FitOptions`; the keywords below override it
    stiffness : a :class:`~pdmp_cli.core.methods.spd.SpdDemo` recorded with one demonstration (times
        in its recording time), learned on the motion's phase and carried by the model
        (``.stiffness_``; rollouts gain ``.stiffness``)
    **settings : the fit options of :data:`~pdmp_cli.core.options.FIT_OPTIONS` by name, and
        the method's hyperparameters (``n_basis=80``, ``alpha_z=48``, ...), as in
        ``configs/default.yaml``. The fit options:

        - ``period``: seconds; ``None`` estimates it from several cycles, or takes a closed
          demonstration as one cycle (the fit's notes say which)
        - ``phase``: ``"time"``, or ``"oscillator"`` to fit each sample at the adaptive
          oscillator's phase (a demonstration whose speed drifts); the model replays at the
          frequency it settled on
        - ``segment``: ``"auto"`` fits only the steady rhythmic part of a multi-cycle recording
          with a clear non-rhythmic head or tail (a note names the window); ``"all"`` fits every
          sample
        - ``force``: fit a demonstration beyond the methods' reach anyway (with a note)
        - ``position``: also learn the positions of a pose demonstration (default True)

    Returns
    -------
    The fitted estimator: a :class:`~pdmp_cli.core.dmp.quaternion_dmp.PeriodicQuaternionDmp`
    (``RmpDmp``, ``QpDmp``) of an orientation demonstration, an
    :class:`~pdmp_cli.core.methods.spd.SpdDmp` of SPD profiles: ``.rollout(...)``, ``.period_``,
    ``.fit_report_`` (errors, notes), ...
    """
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.methods.spd import SpdDemo
    from pdmp_cli.core.options import FitOptions

    spec = method_spec(method)
    options, hyperparameters = FitOptions.split(settings, options)
    estimator = spec.estimator_class()(**hyperparameters)
    estimator.resolved_hyperparameters()  # bad values are refused before any work
    if isinstance(demo, list) and not demo:
        raise InputError("demo: expected a demonstration, or a list of one or more")
    profiles = demo if isinstance(demo, list) else [demo]
    if all(isinstance(d, SpdDemo) for d in profiles) or spec.kind == MATRIX:
        return _fit_profile(estimator, profiles, options)
    if stiffness is not None and not isinstance(stiffness, SpdDemo):
        raise InputError(
            f"{option('stiffness')}: expected an SpdDemo (times and matrices, e.g. "
            f"pdmp_cli.read_spd_profile), got {type(stiffness).__name__}"
        )
    if isinstance(demo, list):
        given = [_as_demo(d) for d in demo]
        demos = _distinct(given)
        if len(demos) > 1:
            if stiffness is not None:
                raise InputError(f"{option('stiffness')}: carried by a model of one demonstration")
            model = _fit_several(cast(PeriodicQuaternionDmp, estimator), demos, options)
            return _listing(model, given)
        if len(given) > 1:  # copies of one: fitted as it, every input listed
            return _listing(estimator.fit(demos[0], options=options, stiffness=stiffness), given)
        demo = demos[0]
    return estimator.fit(_as_demo(demo), options=options, stiffness=stiffness)


def _listing(model: PeriodicQuaternionDmp, given: list[Trajectory]) -> PeriodicQuaternionDmp:
    """``model`` with every demonstration it was given in its provenance, copies included."""
    model.inputs_ = [(d.source, d.sha256, len(d)) for d in given]
    return model


def _fit_profile(estimator, profiles: list, options: FitOptions):
    """A matrix method on SPD demonstrations (:class:`~pdmp_cli.core.methods.spd.SpdDemo`), as
    ``pdmp fit --method spd`` fits them; any other pairing of method and data is refused."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.methods.spd import SpdDemo

    method = estimator.method
    if estimator.kind != MATRIX:
        matrix = next(m for m in METHODS.values() if m.kind == MATRIX).name
        raise InputError(
            f"{option('method', method)} fits orientations; an SpdDemo is a matrix profile: "
            f"give {option('method', matrix)}"
        )
    if not all(isinstance(d, SpdDemo) for d in profiles):
        raise InputError(
            f"{option('method', method)} fits SPD profiles (SpdDemo: times and matrices, e.g. "
            "from pdmp_cli.read_spd_profile), not orientation trajectories"
        )
    return estimator.fit(profiles[0] if len(profiles) == 1 else profiles, options=options)


def _distinct(demos: list[Trajectory]) -> list[Trajectory]:
    """The demonstrations, each recording once: one whose data has the SHA-256 of an earlier
    one (a copy, another path to the file) is left out, with a note on the first."""
    from dataclasses import replace

    from pdmp_cli.core.errors import Message

    kept: list[Trajectory] = []
    for demo in demos:
        same = next((k for k in kept if demo.sha256 and k.sha256 == demo.sha256), None)
        if same is None:
            kept.append(demo)
            continue
        note = Message(
            f"{demo.source or 'a demonstration'} is the same data as {same.source} (SHA-256 "
            f"{demo.sha256[:12]}...): used once, as combining a copy would only weigh it twice"
        )
        i = kept.index(same)
        kept[i] = replace(same, notes=[*same.notes, note])
    return kept


def _as_demo(demo: Any) -> Trajectory:
    if isinstance(demo, (str, os.PathLike)):
        return read_trajectory(demo)
    return as_trajectory(demo)


def _fit_several(
    estimator: PeriodicQuaternionDmp, demos: list[Trajectory], options: FitOptions
) -> PeriodicQuaternionDmp:
    """Fit one model on several demonstrations (see :func:`fit`)."""
    from pdmp_cli.core.dmp.combine import combine_demonstrations
    from pdmp_cli.core.errors import InputError, Message

    if options.phase != "time":
        raise InputError(
            "phase='oscillator' follows one demonstration's drift; with several demonstrations "
            "each is phased by its own period (phase='time')"
        )
    hp = estimator.resolved_hyperparameters()
    chosen = hp["harmonics"] is None
    combined = combine_demonstrations(
        demos, options, max_harmonics=hp["n_basis"] // 2 if chosen else None
    )
    if chosen:  # the order one demonstration alone supports, not all the samples together
        estimator.harmonics = combined.harmonics
    try:
        estimator.fit(
            combined.traj,
            sample_phase=combined.phase,
            options=replace(options, period=combined.period_s),
        )
    finally:
        if chosen:
            estimator.harmonics = None
    if chosen:
        estimator.fit_report_.notes.append(
            Message(
                f"smoothed with {combined.harmonics} harmonics, the most cross-validation "
                "chooses for any one of the demonstrations alone; "
                f"{option('harmonics')} sets them"
            )
        )
    estimator.fit_report_.period_source = combined.source
    estimator.fit_report_.duration_s = float(cast(float, combined.duration_s))
    estimator.fit_report_.cycles = combined.cycles
    estimator.inputs_ = combined.inputs
    return estimator


def save_model(model: Estimator, path: PathLike) -> None:
    """Write a fitted (or loaded) model as a pdmp model file, atomically.

    A model from :func:`load_model` is written back as it was read (the same diagnostics and
    provenance).
    """
    from pdmp_cli.io import model_json
    from pdmp_cli.io.atomic import write_atomic

    write_atomic(os.fspath(path), model_json.dumps(_model_file(model)).encode())


def _model_file(model: Estimator) -> Any:
    """The :class:`~pdmp_cli.io.model_json.ModelFile` of a fitted or loaded estimator."""
    from pdmp_cli.io import model_json

    if getattr(model, "fit_report_", None) is not None:
        return model_json.model_from_fit(model)
    loaded = getattr(model, "model_file_", None)
    if loaded is None:
        model._check_fitted()
        raise ValueError("this model was neither fitted nor loaded; nothing to save")
    return loaded


def load_model(path: PathLike) -> Estimator:
    """Read a model file (any version pdmp reads) into a fitted estimator, ready to
    ``.rollout(...)``: a :class:`~pdmp_cli.core.dmp.quaternion_dmp.PeriodicQuaternionDmp` of an
    orientation method, an :class:`~pdmp_cli.core.methods.spd.SpdDmp` of an SPD profile (its
    ``.kind`` says which)."""
    from pdmp_cli.io import model_json
    from pdmp_cli.io.tabular import MODEL_MAX_BYTES, display_name, read_bytes

    source = os.fspath(path)
    model = model_json.loads(
        read_bytes(source, limit=MODEL_MAX_BYTES, what="model file"), display_name(source)
    )
    estimator = model_json.estimator_from_model(model)
    estimator.model_file_ = model
    return estimator


def read_spd_profile(source: PathLike, *, drop_invalid: bool = False) -> SpdDemo:
    """An SPD profile (stiffness, damping) from a CSV file: ``t`` and the matrix entries by name
    (``k11,k12,...``, the upper triangle or all n^2), as ``pdmp fit --method spd`` reads it; a
    :class:`~pdmp_cli.core.methods.spd.SpdDemo` for ``SpdDmp().fit`` or ``fit(..., stiffness=)``.
    Rows that are not symmetric positive definite are refused (``drop_invalid`` drops them)."""
    from pdmp_cli.io.spd_table import read_spd

    demo, _ = read_spd(os.fspath(source), drop_invalid=drop_invalid)
    return demo


def methods() -> dict[str, str]:
    """The registered methods and their one-line summaries."""
    return {name: spec.summary for name, spec in METHODS.items()}
