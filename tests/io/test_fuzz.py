"""Fuzzing: whatever bytes arrive, the readers and the model loader raise only pdmp's own errors."""

from __future__ import annotations

import copy
import json

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError, ModelFormatError
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io import model_json
from pdmp_cli.io.tabular import read_samples

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CELLS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", " ", "nan", "abc", "1e400", "-0", "0x10", "1,5", '"', "#"]),
    st.integers(-(10**20), 10**20).map(str),
)
HEADERS = st.lists(
    st.sampled_from(
        ["t", "time", "qw", "qx", "qy", "qz", "w", "x", "y", "z", "orientation.w", "q_w", "foo", ""]
    ),
    min_size=1,
    max_size=9,
)


@FUZZ
@given(st.binary(max_size=400))
def test_csv_reader_on_random_bytes(data: bytes) -> None:
    try:
        read_samples("fuzz.csv", data=data)
    except InputError:
        pass


@FUZZ
@given(
    HEADERS,
    st.lists(st.lists(CELLS, min_size=0, max_size=10), max_size=12),
    st.sampled_from([",", ";", "\t", " "]),
)
def test_csv_reader_on_random_tables(header, rows, sep) -> None:
    text = sep.join(header) + "\n" + "\n".join(sep.join(r) for r in rows)
    try:
        raw = read_samples("fuzz.csv", data=text.encode())
    except InputError:
        return
    assert raw.q_wxyz.shape == (len(raw.t), 4)
    try:
        trajectory_from_samples(raw.t, raw.q_wxyz, drop_invalid=True, row_offset=raw.row_offset)
    except InputError:
        pass


@FUZZ
@given(st.text(max_size=300))
def test_tum_like_text(text: str) -> None:
    try:
        read_samples("fuzz.txt", data=("# tum\n" + text).encode())
    except InputError:
        pass


def _model_dict() -> dict:
    motion = synthetic.wiping()
    t = np.arange(200) * motion.period_s / 200
    est = RmpDmp(n_basis=6).fit(trajectory_from_samples(t, motion.q_wxyz(t)))
    return json.loads(
        model_json.dumps(
            model_json.model_from_fit(est, est.fit_report_, input_name="d", sha256="0")
        )
    )


VALID = _model_dict()


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


PATHS = list(_paths(VALID))
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-2, 2), max_size=5),
    st.just({}),
    st.just([[]]),
)


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(PATHS), VALUES, st.booleans()), min_size=1, max_size=4))
def test_model_loader_on_mutated_models(mutations) -> None:
    d = json.loads(json.dumps(VALID))
    for path, value, delete in mutations:
        node = d
        try:
            for key in path[:-1]:
                node = node[key]
            if delete and isinstance(node, dict):
                node.pop(path[-1], None)
            else:
                node[path[-1]] = copy.deepcopy(value)  # hypothesis may reuse one {} object
        except (KeyError, IndexError, TypeError):
            continue
    text = json.dumps(d, allow_nan=True)
    try:
        model = model_json.loads(text, "m.json")
    except ModelFormatError:
        return
    est = model_json.estimator_from_model(model)  # a model that loads rolls out, or says why
    try:
        roll = est.rollout(n_samples=5, dt=0.01)
    except InputError:
        return
    assert np.all(np.isfinite(roll.q_wxyz))


@FUZZ
@given(st.binary(max_size=300))
def test_model_loader_on_random_bytes(data: bytes) -> None:
    try:
        model_json.loads(data, "m.json")
    except ModelFormatError:
        pass
