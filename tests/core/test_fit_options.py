"""The fit options: declared once (``FIT_OPTIONS``), carried as one :class:`FitOptions` from
the flags, a config file or the API's keywords through the estimator to the rules."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import pdmp_cli as pdmp
from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.options import FIT_OPTIONS, FitOptions
from pdmp_cli.core.schema import ParameterError

ROOT = Path(__file__).resolve().parents[2]
STIFFNESS = ROOT / "sample_data" / "stiffness.csv"


def _pdmp(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True, cwd=cwd
    )


def _recording() -> tuple[np.ndarray, np.ndarray]:
    """Four cycles of shaking after a still second: the segment rule keeps the cycles."""
    motion = synthetic.shaking(period_s=1.0)
    dt = 0.01
    t = np.arange(round(4.0 / dt)) * dt
    q = np.vstack([np.repeat(motion.q_wxyz(t[:1]), 100, axis=0), motion.q_wxyz(t)])
    return np.arange(len(q)) * dt, q


def test_fields_are_the_declared_options_with_their_defaults() -> None:
    declared = {p.name: p.default for p in FIT_OPTIONS if p.name != "method"}
    assert {f.name: getattr(FitOptions(), f.name) for f in fields(FitOptions)} == declared


@pytest.mark.parametrize(
    ("given", "error", "match"),
    [
        ({"segment": "some"}, InputError, r"segment=\.\.\.: expected one of 'auto', 'all'"),
        ({"phase": 3}, InputError, r"phase=\.\.\.: expected one of 'time', 'oscillator'"),
        ({"force": 1}, ParameterError, "force: expected true or false, got 1"),
        ({"position": "no"}, ParameterError, "position: expected true or false"),
        ({"period": 0.0}, ParameterError, r"period: expected a number in \[0.001"),
    ],
)
def test_each_value_is_checked_by_its_declaration(given: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        FitOptions(**given)


def test_split_takes_the_options_and_leaves_the_hyperparameters() -> None:
    base = FitOptions(period=2.0)
    options, rest = FitOptions.split({"segment": "all", "n_basis": 30, "force": True}, base)
    assert options == FitOptions(period=2.0, segment="all", force=True)
    assert rest == {"n_basis": 30}
    assert options.given() == {"period": 2.0, "segment": "all", "force": True}


def test_an_options_object_and_keywords_fit_alike() -> None:
    t, q = _recording()
    by_keyword = pdmp.fit((t, q), segment="all", period=1.0)
    by_object = pdmp.fit((t, q), options=FitOptions(segment="all", period=1.0))
    overridden = pdmp.fit((t, q), options=FitOptions(segment="auto"), segment="all", period=1.0)
    steady = pdmp.fit((t, q), period=1.0)
    assert by_keyword.fit_report_.samples == by_object.fit_report_.samples == len(t)
    np.testing.assert_array_equal(by_keyword.weights_, by_object.weights_)
    np.testing.assert_array_equal(by_keyword.weights_, overridden.weights_)
    assert steady.fit_report_.samples < len(t)  # the segment rule dropped the still head


def test_the_estimator_takes_the_same_options() -> None:
    t, q = _recording()
    est = pdmp.RmpDmp().fit((t, q), segment="all", period=1.0)
    np.testing.assert_array_equal(
        est.weights_, pdmp.fit((t, q), segment="all", period=1.0).weights_
    )
    with pytest.raises(InputError, match=r"n_basis=\.\.\.: not a fit option"):
        pdmp.RmpDmp().fit((t, q), n_basis=30)


def test_a_config_file_sets_a_fit_option_as_its_flag_does(tmp_path: Path) -> None:
    t, q = _recording()
    rows = "\n".join(
        f"{a:.3f},{b:.17g},{c:.17g},{d:.17g},{e:.17g}" for a, (b, c, d, e) in zip(t, q, strict=True)
    )
    (tmp_path / "rec.csv").write_text("t,qw,qx,qy,qz\n" + rows + "\n")
    (tmp_path / "all.yaml").write_text("segment: all\nperiod: 1.0\n")
    by_flag = _pdmp(
        "fit", "rec.csv", "--segment", "all", "--period", "1", "-o", "a.json", cwd=tmp_path
    )
    by_file = _pdmp("fit", "rec.csv", "--config", "all.yaml", "-o", "b.json", cwd=tmp_path)
    steady = _pdmp("fit", "rec.csv", "--period", "1", "-o", "c.json", cwd=tmp_path)
    assert by_flag.returncode == by_file.returncode == steady.returncode == 0, by_file.stderr
    a, b, c = (json.loads((tmp_path / n).read_text()) for n in ("a.json", "b.json", "c.json"))
    assert a["state"] == b["state"] and a["state"] != c["state"]
    assert f"{len(t)} samples" in by_file.stderr


def test_a_bad_config_value_names_the_key(tmp_path: Path) -> None:
    (tmp_path / "c.yaml").write_text("force: 1\n")
    res = _pdmp("fit", str(STIFFNESS), "--config", "c.yaml", cwd=tmp_path)
    assert res.returncode == 3, res.stderr  # a bad input file, as every config error
    assert res.stderr.strip() == "pdmp: error: c.yaml: key force: expected true or false, got 1"


@pytest.mark.parametrize(
    ("args", "flag"),
    [(["--segment", "all"], "--segment"), (["--orientation-only"], "--orientation-only")],
)
def test_a_method_refuses_the_options_it_does_not_honour(
    tmp_path: Path, args: list[str], flag: str
) -> None:
    res = _pdmp("fit", str(STIFFNESS), "--method", "spd", *args, "-o", "m.json", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert flag in res.stderr and "does not apply to --method spd" in res.stderr
    assert "--period" in res.stderr  # what it does take
    assert not (tmp_path / "m.json").exists()


def test_the_api_refuses_them_too() -> None:
    profile = pdmp.read_spd_profile(STIFFNESS)
    with pytest.raises(InputError, match=r"force=True does not apply to method spd"):
        pdmp.fit(profile, method="spd", force=True)
    with pytest.raises(InputError, match=r"position=False does not apply to method spd"):
        pdmp.fit(profile, method="spd", options=FitOptions(position=False))


def test_a_yes_no_option_is_suggested_as_its_flag() -> None:
    from pdmp_cli.cli.output import flag_spelling

    assert flag_spelling("position", False) == "--orientation-only"
    assert flag_spelling("force", True) == "--force"
    assert flag_spelling("segment", "all") == "--segment all"


@pytest.mark.parametrize(
    ("yaml", "args", "message"),
    [
        ("segment: all\n", ["--method", "spd"], "key segment: does not apply to method spd"),
        ("method: spd\nposition: false\n", [], "key position: does not apply to method spd"),
        ("centre: first\n", ["--method", "qp"], "key centre: applies to method rmp, not to"),
    ],
)
def test_a_config_key_a_method_refuses_names_the_file_and_key(
    tmp_path: Path, yaml: str, args: list[str], message: str
) -> None:
    (tmp_path / "c.yaml").write_text(yaml)
    res = _pdmp("fit", str(STIFFNESS), "--config", "c.yaml", *args, "-o", "m.json", cwd=tmp_path)
    assert res.returncode == 3, res.stderr
    assert res.stderr.startswith(f"pdmp: error: c.yaml: {message}"), res.stderr
    assert "--" not in res.stderr  # a config key, not a flag
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("options", [{"period": 2.0}, "x", 0, {}])
def test_options_of_another_type_are_refused(options) -> None:
    t, q = _recording()
    with pytest.raises(InputError, match=r"options=\.\.\.: expected a FitOptions"):
        pdmp.fit((t, q), options=options)
    with pytest.raises(InputError, match=r"options=\.\.\.: expected a FitOptions"):
        pdmp.RmpDmp().fit((t, q), options=options)


@pytest.mark.parametrize("value", [np.True_, True, 10**400])
def test_a_boolean_or_a_huge_integer_is_not_a_period(value) -> None:
    with pytest.raises(ParameterError, match="period: expected a number"):
        FitOptions(period=value)


def test_a_period_longer_than_the_demonstration_is_announced() -> None:
    t, q = _recording()  # 5 s
    notes = [str(n) for n in pdmp.fit((t, q), period=16.0).fit_report_.notes]
    assert any("covers 31 % of the given period=16.0 cycle" in n for n in notes), notes
    assert not any("covers" in str(n) for n in pdmp.fit((t, q), period=1.0).fit_report_.notes)


@pytest.mark.parametrize("period", ["0.001", "0.01"])
def test_an_oscillator_started_too_fast_is_refused_not_nan(tmp_path: Path, period: str) -> None:
    shaking = str(ROOT / "sample_data" / "shaking.csv")
    res = _pdmp("phase", shaking, "--oscillator", "--period", period, "-o", "tr.csv", cwd=tmp_path)
    assert res.returncode == 3 and "shorter than 4 samples" in res.stderr, res.stderr
    assert res.stderr.count("\n") <= 2 and "nan" not in res.stderr
    assert not (tmp_path / "tr.csv").exists()
    fit = _pdmp("fit", shaking, "--phase", "oscillator", "--period", period, cwd=tmp_path)
    assert fit.returncode == 3 and "shorter than 4 samples" in fit.stderr
