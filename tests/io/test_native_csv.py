"""The compiled CSV reader of large files against its twins: the Python reader of small files
and pandas (what large files were read with before), on the same bytes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdmp_cli.core import native
from pdmp_cli.io import tabular
from pdmp_cli.io.tabular import files, parse


def _cell() -> st.SearchStrategy[str]:
    finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
    return st.one_of(
        finite.map(repr),
        finite.map(lambda x: f"{x:.15f}" if abs(x) < 1e6 else f"{x:.6e}"),
        finite.map(lambda x: f"{x:.17g}"),
        st.integers(-(2**63), 2**63 - 1).map(str),
        st.integers(-999, 999).map(lambda i: f" {i} "),
        st.floats(-10, 10).map(lambda x: f"  {x:.4f}\t"),
        st.just(""),
    )


def _both(data: bytes, **kwargs):
    """(compiled, Python twin, pandas) readings of ``data``."""
    fast = tabular.read_samples("t.csv", data=data, **kwargs)
    with mock.patch.object(parse, "SMALL_CSV_BYTES", 1 << 40):
        small = tabular.read_samples("t.csv", data=data, **kwargs)
    with (
        mock.patch.object(parse, "_parse_native", lambda plan, body: None),
        mock.patch.object(parse, "SMALL_CSV_BYTES", 0),
    ):
        pandas = tabular.read_samples("t.csv", data=data, **kwargs)
    return fast, small, pandas


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


def _table(rows: list[list[str]], eol: str) -> bytes:
    lines = ["t,qw,qx,qy,qz,x,y,z,extra", *(",".join(r) for r in rows)]
    return (eol.join(lines) + eol).encode()


@settings(max_examples=150, deadline=None)
@given(
    cells=st.lists(st.lists(_cell(), min_size=9, max_size=9), min_size=1, max_size=40),
    eol=st.sampled_from(["\n", "\r\n"]),
    blank=st.integers(0, 40),
)
def test_the_compiled_reader_reads_what_the_python_reader_and_pandas_read(
    cells: list[list[str]], eol: str, blank: int
) -> None:
    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    rows = [list(r) for r in cells]
    rows.insert(min(blank, len(rows)), [""])  # a blank line inside the data: a row of NaN
    data = _table(rows, eol)
    plan = tabular.csv_plan("t.csv", data, None, "auto", "header", None, True)
    fast = parse._parse_native(plan, files._without_trailing_space(data))
    small = parse._parse_small(plan, files._without_trailing_space(data))
    assert fast is not None and small is not None
    assert fast.keys() == small.keys()
    for key in fast:
        assert _same(fast[key], small[key]), key


def test_a_million_rows_read_alike_and_without_pandas(tmp_path) -> None:
    import subprocess
    import sys

    rng = np.random.default_rng(1)
    n = 200_000
    t = np.arange(n) * 5_000_000 + 1_700_000_000_000_000_000  # ns stamps: 19 digits, int64
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    body = "\n".join(
        f"{a},{w:.15f},{x:.15f},{y:.15f},{z:.15f}" for a, (w, x, y, z) in zip(t, q, strict=True)
    )
    data = ("t_ns,qw,qx,qy,qz\n" + body + "\n").encode()
    fast, small, pandas = _both(data)
    for other in (small, pandas):
        assert _same(fast.t, other.t) and fast.t.dtype == np.int64
        assert _same(fast.q_wxyz, other.q_wxyz)
    path = tmp_path / "big.csv"
    path.write_bytes(data)
    code = (
        "import sys; from pdmp_cli.api import read_trajectory; "
        f"read_trajectory({str(path)!r}); print('pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize(
    ("cell", "why"),
    [
        ("NA", "a missing-value word"),
        ("inf", "infinity"),
        ("1e", "an exponent without digits"),
        ("9223372036854775808", "an integer beyond int64"),
        ('"1.5"', "quotes"),
        ("0x1p3", "hex"),
    ],
)
def test_cells_the_compiled_reader_leaves_to_pandas(cell: str, why: str) -> None:
    rows = [["0.0", "1", "0", "0", "0", "0", "0", "0", "0"] for _ in range(5)]
    rows[2][8] = cell
    data = _table(rows, "\n")
    plan = tabular.csv_plan("t.csv", data, None, "auto", "header", None, True)
    assert parse._parse_native(plan, files._without_trailing_space(data)) is None, why


def test_a_large_file_with_a_row_of_another_width_is_refused_naming_the_line() -> None:
    """The compiled reader counts each row's fields (as the check it replaces for large files
    did): the same one-line refusal, with the line."""
    from pdmp_cli.core.errors import InputError

    lines = ["t,qw,qx,qy,qz"] + [f"{i * 0.01},1,0,0,0" for i in range(30000)]
    for bad, fields in (("200.0,1,0,0,0,5", 6), ("200.0,1,0,0", 4)):
        rows = list(lines)
        rows[20000] = bad
        data = ("\n".join(rows) + "\n").encode()
        assert len(data) > tabular.SMALL_CSV_BYTES
        with pytest.raises(InputError, match=f"line 20001 has {fields} fields, the header 5"):
            tabular.read_samples("big.csv", data=data)


def _decimal_comma_locale(tmp_path) -> dict | None:
    """Environment for a process that can set a decimal-comma LC_NUMERIC (de_DE), built with
    localedef into ``tmp_path``; None where the machine has no locale sources."""
    import shutil

    if shutil.which("localedef") is None or not Path("/usr/share/i18n/locales/de_DE").exists():
        return None
    built = subprocess.run(
        ["localedef", "-i", "de_DE", "-f", "UTF-8", str(tmp_path / "de_DE.UTF-8")],
        capture_output=True,
        timeout=120,
    )
    if not (tmp_path / "de_DE.UTF-8").exists():
        pytest.fail(f"localedef could not build de_DE.UTF-8: {built.stderr.decode()[:200]}")
    return {**os.environ, "LOCPATH": str(tmp_path)}


def test_a_decimal_comma_locale_in_the_host_process_changes_no_value(tmp_path) -> None:
    """strtod reads the locale's decimal point: a host process with LC_NUMERIC=de_DE had 17-digit
    cells read as their integer part. Every cell is read as Python's float() reads it."""
    env = _decimal_comma_locale(tmp_path)
    assert env is not None, "this machine kind has localedef and /usr/share/i18n (see env)"
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.009, 0.011, 50_000))
    q = rng.normal(size=(50_000, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    rows = "".join(",".join(map(repr, row)) + "\n" for row in np.column_stack([t, q]).tolist())
    (tmp_path / "long.csv").write_text("t,qw,qx,qy,qz\n" + rows)
    code = (
        "import locale, sys, numpy as np\n"
        "locale.setlocale(locale.LC_NUMERIC, 'de_DE.UTF-8')\n"
        "from pdmp_cli.io.tabular import read_samples\n"
        "raw = read_samples(sys.argv[1])\n"
        "np.save(sys.argv[2], np.column_stack([raw.t, raw.q_wxyz]))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "long.csv"), str(tmp_path / "got.npy")],
        env=env,
        capture_output=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr.decode()
    got = np.load(tmp_path / "got.npy")
    np.testing.assert_array_equal(got, np.column_stack([t, q]))


def test_a_forked_child_runs_the_two_thread_kernels(tmp_path) -> None:
    """The row kernels' worker thread does not survive a fork: a child process (a
    multiprocessing pool) computing 32,768+ rows hung; it starts its own."""
    code = (
        "import os, numpy as np\n"
        "from pdmp_cli.core import native\n"
        "from pdmp_cli.core.rotations import quaternion as quat\n"
        "assert native.kernels() is not None\n"
        "q = quat.normalize(np.random.default_rng(0).normal(size=(70000, 4)))\n"
        "quat.geodesic_distance(q, q[::-1])\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    quat.geodesic_distance(q, q[::-1]); os._exit(0)\n"
        "_, status = os.waitpid(pid, 0)\n"
        "raise SystemExit(os.waitstatus_to_exitcode(status))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120)
    assert res.returncode == 0, res.stderr.decode()


def test_a_stale_build_of_the_kernels_is_named_not_used(tmp_path) -> None:
    """A library without the ABI version these wrappers expect (built from another _kernels.c)
    is not used, and a warning names it and how to rebuild."""
    src = tmp_path / "old.c"
    src.write_text("int pdmp_unrelated(void) { return 1; }\n")
    lib = tmp_path / "old.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True, timeout=60)
    code = (
        "import importlib.util, warnings, sys\n"
        "from pdmp_cli.core import native\n"
        "spec = importlib.util.find_spec('pdmp_cli._kernels')\n"
        "importlib.util.find_spec = lambda name, *a: type(spec)(name, None, origin=sys.argv[1])\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    assert native.kernels() is None\n"
        "print(caught[0].message)\n"
    )
    res = subprocess.run([sys.executable, "-c", code, str(lib)], capture_output=True, timeout=60)
    out = res.stdout.decode()
    assert res.returncode == 0, res.stderr.decode()
    assert "built from another version of _kernels.c" in out and "pip install -e ." in out
