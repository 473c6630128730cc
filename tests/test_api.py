"""The public Python API: the README's snippet runs, estimators take arrays, the API and the
commands give the same model, and ``import pdmp_cli`` stays light."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pdmp_cli as pdmp
from pdmp_cli import synthetic
from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]


def readme_snippet() -> str:
    readme = (REPO / "README.md").read_text()
    block = readme.split("<!-- python-api -->\n```python\n", 1)[1]
    return block.split("```", 1)[0]


def test_the_readme_snippet_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shutil.copy(REPO / "sample_data" / "wiping.bag", tmp_path / "demo.bag")
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(readme_snippet(), "README.md", "exec"), scope)
    demo, model, out, same = scope["demo"], scope["model"], scope["out"], scope["same"]
    assert isinstance(demo, pdmp.Trajectory) and demo.source.endswith("demo.bag")
    assert isinstance(model, pdmp.QpDmp) and model.period_ == 2.0
    assert out.q_wxyz.shape == (1200, 4) and out.omega.shape == (1200, 3)
    np.testing.assert_array_equal(out.q_wxyz[0], demo.q_wxyz[0])
    assert out.p_xyz is not None  # the bag has positions: a pose model
    again = same.rollout(cycles=3, rate=200.0, start=demo.q_wxyz[0])
    np.testing.assert_allclose(again.q_wxyz, out.q_wxyz, rtol=0, atol=1e-14)
    saved = json.loads((tmp_path / "model.json").read_text())
    assert saved["provenance"]["input"].endswith("demo.bag")
    tum = (tmp_path / "replay.tum").read_text().splitlines()
    assert tum[0].startswith("# timestamp") and len(tum) == 1201


def test_api_fit_equals_the_command(tmp_path: Path) -> None:
    demo = REPO / "sample_data" / "shaking.csv"
    cli = tmp_path / "cli.json"
    res = subprocess.run(
        [*PDMP, "fit", str(demo), "--method", "qp", "--basis", "80", "--period", "0.8", "-o", cli],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    model = pdmp.fit(pdmp.read_trajectory(demo), method="qp", period=0.8, n_basis=80)
    pdmp.save_model(model, tmp_path / "api.json")
    a = json.loads(cli.read_text())
    b = json.loads((tmp_path / "api.json").read_text())
    a["provenance"].pop("input"), b["provenance"].pop("input")
    assert a == b


def test_estimators_take_arrays() -> None:
    motion = synthetic.wiping()
    t = np.arange(400) * motion.period_s / 400
    q = motion.q_wxyz(t)
    one = pdmp.RmpDmp(n_basis=40).fit(t, q)
    two = pdmp.fit((t, q), n_basis=40)
    np.testing.assert_array_equal(one.weights_, two.weights_)
    assert one.fit_report_.max_error_rad < 1e-4
    assert one.input_ == "<arrays>" and len(one.input_sha256_) == 64


def test_saving_a_loaded_model_writes_it_back_unchanged(tmp_path: Path) -> None:
    source = REPO / "tests" / "data" / "wiping_rmp_v1.json"
    model = pdmp.load_model(source)
    pdmp.save_model(model, tmp_path / "m.json")
    again = pdmp.load_model(tmp_path / "m.json")
    np.testing.assert_array_equal(again.weights_, model.weights_)
    assert json.loads((tmp_path / "m.json").read_text())["version"] == 2


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda d: pdmp.fit(d, method="dmp"), "method: expected one of rmp, qp"),
        (lambda d: pdmp.fit(d, alpha_z=2e4), r"alpha_z: expected a number in \(0, 10000\]"),
        (lambda d: pdmp.fit(d, method="qp", centre="first"), "centre: not an option of method qp"),
        (lambda d: pdmp.fit(d, bogus=1), "bogus: not an option"),
        (lambda d: pdmp.fit((d.t_s, d.q_wxyz[:, :3])), r"q_wxyz of shape \(n, 4\)"),
        (lambda d: pdmp.fit([1, 2, 3]), "expected a Trajectory"),
    ],
)
def test_bad_calls_raise_pdmp_errors(call, match: str) -> None:
    motion = synthetic.wiping()
    t = np.arange(200) * motion.period_s / 200
    demo = pdmp.Trajectory(t_s=t, q_wxyz=motion.q_wxyz(t))
    with pytest.raises(pdmp.PdmpError, match=match):
        call(demo)


def test_rollout_requests_are_checked_once_for_all_entry_points() -> None:
    model = pdmp.load_model(REPO / "tests" / "data" / "wiping_rmp_v1.json")
    for kwargs, match in (
        ({"n_samples": 0, "dt": 0.01}, "samples: expected an integer of at least 1"),
        ({"n_samples": 10, "dt": -0.01}, "step: expected a finite positive number"),
        ({"cycles": 1, "amplitude": -1.0}, r"amplitude: expected a number in \[0.001, 1000\]"),
        ({"cycles": float("nan")}, r"cycles: expected a number in \(0, 1e\+09\], got nan"),
        ({"cycles": 1, "duration": 2}, "give cycles or duration"),
    ):
        with pytest.raises(pdmp.InputError, match=match):
            model.rollout(**kwargs)
        if "cycles" not in kwargs and "duration" not in kwargs:
            with pytest.raises(pdmp.InputError, match=match):
                model.rollout_many(np.array([[1.0, 0, 0, 0]]), **kwargs)
    n, dt = model.samples_for(cycles=2, rate=100.0)
    assert (n, dt) == (400, 0.01)


def test_import_pdmp_cli_is_light_and_exports_what_all_says() -> None:
    code = (
        "import sys, pdmp_cli; heavy = [m for m in ('numpy', 'pandas', 'scipy', 'matplotlib') "
        "if m in sys.modules]; print(heavy); "
        "print(all(getattr(pdmp_cli, n) is not None for n in pdmp_cli.__all__))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == "[]" and out[1] == "True"
    assert (REPO / "pdmp_cli" / "py.typed").exists()


class TwinDmp(pdmp.RmpDmp):
    """A third method, registered at run time as CONTRIBUTING.md says: one class, one entry."""

    method = "twin"


def test_a_method_registered_in_the_table_fits_saves_and_loads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pdmp_cli.core.methods import METHODS, MethodSpec

    spec = MethodSpec(
        "twin", "RMP-DMP under another name", METHODS["rmp"].params, f"{__name__}:TwinDmp"
    )
    monkeypatch.setitem(METHODS, "twin", spec)
    demo = pdmp.read_trajectory(REPO / "sample_data" / "wiping.csv")
    twin = pdmp.fit(demo, method="twin", n_basis=30)
    rmp = pdmp.fit(demo, method="rmp", n_basis=30)
    assert isinstance(twin, TwinDmp)
    np.testing.assert_array_equal(twin.weights_, rmp.weights_)
    pdmp.save_model(twin, tmp_path / "twin.json")
    assert json.loads((tmp_path / "twin.json").read_text())["method"] == "twin"
    again = pdmp.load_model(tmp_path / "twin.json")
    assert isinstance(again, TwinDmp)
    # the same parameters; a loaded model's arrays may be summed in another order by BLAS
    np.testing.assert_allclose(
        again.rollout(cycles=1).q_wxyz, rmp.rollout(cycles=1).q_wxyz, rtol=0, atol=1e-14
    )


class HooklessDmp(pdmp.RmpDmp):
    """A method that forgot a hook the base declares abstract."""

    method = "hookless"
    _integrate = pdmp.PeriodicQuaternionDmp._integrate  # the abstract declaration again


class UnsteppedDmp(pdmp.PeriodicQuaternionDmp):
    """A complete orientation method without the optional stepping protocol."""

    method = "unstepped"
    _fit_profile = pdmp.RmpDmp._fit_profile
    _integrate = pdmp.RmpDmp._integrate
    _auto_substeps = pdmp.RmpDmp._auto_substeps
    _sign_reference = pdmp.RmpDmp._sign_reference
    _frame_reference = pdmp.RmpDmp._frame_reference
    _tangent_target = staticmethod(pdmp.RmpDmp._tangent_target)
    _linear = pdmp.RmpDmp._linear
    _check_reach = pdmp.RmpDmp._check_reach
    _lift = pdmp.RmpDmp._lift
    _remember = pdmp.RmpDmp._remember
    _online_goal = pdmp.RmpDmp._online_goal


class SpdTwinDmp(pdmp.SpdDmp):
    method = "spdtwin"


def test_a_method_missing_a_hook_is_refused_at_registration(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from pdmp_cli.core.methods import METHODS, MethodSpec

    spec = MethodSpec("hookless", "no rollout", METHODS["rmp"].params, f"{__name__}:HooklessDmp")
    monkeypatch.setitem(METHODS, "hookless", spec)
    with pytest.raises(TypeError, match=r"hookless: .*HooklessDmp lacks _integrate"):
        spec.estimator_class()
    with pytest.raises(TypeError, match="lacks _integrate"):
        pdmp.fit(REPO / "sample_data" / "wiping.csv", method="hookless")
    wrong = MethodSpec("other", "a class of another method", (), f"{__name__}:TwinDmp")
    with pytest.raises(TypeError, match="not an Estimator with method = 'other'"):
        wrong.estimator_class()


def test_a_method_without_the_stepping_protocol_fits_but_is_not_followed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from pdmp_cli.core.methods import METHODS, MethodSpec
    from pdmp_cli.core.online.learn import OnlineLearner

    spec = MethodSpec(
        "unstepped", "RMP-DMP, no stepping", METHODS["rmp"].params, f"{__name__}:UnsteppedDmp"
    )
    monkeypatch.setitem(METHODS, "unstepped", spec)
    assert not spec.steps_in_phase() and not spec.learns_online()
    assert METHODS["rmp"].steps_in_phase() and METHODS["qp"].learns_online()
    model = pdmp.fit(REPO / "sample_data" / "wiping.csv", method="unstepped", n_basis=30)
    rmp = pdmp.fit(REPO / "sample_data" / "wiping.csv", method="rmp", n_basis=30)
    # the same numbers; RmpDmp's batched and compiled paths may sum them in another order
    np.testing.assert_allclose(
        model.rollout(cycles=1).q_wxyz, rmp.rollout(cycles=1).q_wxyz, rtol=0, atol=1e-12
    )
    with pytest.raises(
        pdmp.InputError, match=r"stepped in phase \(rmp, qp\) to follow, got unstepped"
    ):
        pdmp.Follower(model)
    with pytest.raises(pdmp.InputError, match="unstepped: not learned row by row"):
        OnlineLearner(1.0, "unstepped")


def test_commands_dispatch_on_the_kind_of_a_method(monkeypatch: pytest.MonkeyPatch) -> None:
    """A second matrix method is fitted, saved and refused as a follower by its kind alone."""
    from pdmp_cli.core.methods import MATRIX, METHODS, ORIENTATION, MethodSpec

    assert {m.name: m.kind for m in METHODS.values()} == {
        "rmp": ORIENTATION,
        "qp": ORIENTATION,
        "spd": MATRIX,
    }
    spec = MethodSpec(
        "spdtwin", "SPD under another name", METHODS["spd"].params, f"{__name__}:SpdTwinDmp", MATRIX
    )
    monkeypatch.setitem(METHODS, "spdtwin", spec)
    profile = pdmp.read_spd_profile(REPO / "sample_data" / "stiffness.csv")
    twin = pdmp.fit(profile, method="spdtwin")
    assert isinstance(twin, SpdTwinDmp) and twin.kind == MATRIX
    np.testing.assert_array_equal(
        twin.rollout(cycles=1).k, pdmp.SpdDmp().fit(profile).rollout(cycles=1).k
    )
    with pytest.raises(pdmp.InputError, match="method='spdtwin' fits SPD profiles"):
        pdmp.fit(REPO / "sample_data" / "wiping.csv", method="spdtwin")
    with pytest.raises(pdmp.InputError, match="give method='spd'"):
        pdmp.fit(profile, method="qp")


def test_spd_profiles_through_the_public_api(tmp_path: Path) -> None:
    """Read a stiffness profile, fit it alone and carried by a motion, save and load both."""
    from pdmp_cli import synthetic

    profile = pdmp.read_spd_profile(REPO / "sample_data" / "stiffness.csv")
    alone = pdmp.SpdDmp().fit(profile)
    pdmp.save_model(alone, tmp_path / "k.json")
    again = pdmp.load_model(tmp_path / "k.json")
    np.testing.assert_array_equal(again.rollout(cycles=2).k, alone.rollout(cycles=2).k)
    t = profile.t_s
    motion = synthetic.wiping(period_s=2.0)
    model = pdmp.fit((t, motion.q_wxyz(t)), period=2.0, stiffness=profile)
    pdmp.save_model(model, tmp_path / "m.json")
    loaded = pdmp.load_model(tmp_path / "m.json")
    roll = loaded.rollout(cycles=1)
    np.testing.assert_array_equal(roll.stiffness.k, model.rollout(cycles=1).stiffness.k)
    from pdmp_cli.core.errors import InputError

    with pytest.raises(InputError, match="carried by a model of one demonstration"):
        pdmp.fit([(t, motion.q_wxyz(t))] * 2, period=2.0, stiffness=profile)


def _model_and_motion():
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    return pdmp.fit((t, motion.q_wxyz(t))), (t, motion.q_wxyz(t))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m, d: pdmp.fit([]), "expected a demonstration"),
        (lambda m, d: pdmp.fit(d, segment="none"), "expected one of 'auto', 'all'"),
        (lambda m, d: pdmp.fit(d, phase="clock"), "expected one of 'time', 'oscillator'"),
        (lambda m, d: pdmp.fit(d, stiffness=np.eye(3)), "expected an SpdDemo"),
        (lambda m, d: pdmp.fit(d, method="spd"), "fits SPD profiles"),
        (
            lambda m, d: pdmp.read_trajectory(REPO / "sample_data" / "wiping.csv", time_unit="min"),
            "'s', 'ms', 'us', 'ns'",
        ),
        (lambda m, d: m.rollout(start=[1, 0, 0]), "start=...: expected a unit quaternion"),
        (lambda m, d: m.rollout(start=[2, 0, 0, 0]), "got norm 2"),
        (lambda m, d: m.rollout(start_velocity=[1, 0]), "expected 3 finite numbers"),
        (lambda m, d: m.rollout(start_sample=10**30), "expected 0 to 2^53 samples"),
        (lambda m, d: m.rollout(goal=[0, 0, 0, 0]), "goal=...: expected a unit quaternion"),
        (lambda m, d: m.rollout(goal=[2, 0, 0, 0]), "got norm 2"),
        (lambda m, d: m.rollout_many([[np.nan, 0, 0, 0]], n_samples=8, dt=0.01), "row 0"),
    ],
)
def test_the_api_refuses_what_the_cli_refuses(call, message: str) -> None:
    """Each of these raised a bare ValueError, IndexError, KeyError, AttributeError or
    OverflowError, or returned zero or norm-2 quaternions, or NaN rollouts."""
    from pdmp_cli.core.errors import InputError

    model, demo = _model_and_motion()
    with pytest.raises(InputError, match=re.escape(message)):
        call(model, demo)


def test_an_spd_profile_fits_through_the_api() -> None:
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.methods.spd import SpdDemo

    t = np.arange(600) / 100.0
    profile = SpdDemo(t, synthetic.stiffness(period_s=2.0).k(t))
    model = pdmp.fit(profile, method="spd")
    assert model.period_ == pytest.approx(2.0, rel=1e-6)
    assert pdmp.fit([profile, profile], method="spd").period_ == pytest.approx(2.0, rel=1e-6)
    with pytest.raises(InputError, match="give method='spd'"):
        pdmp.fit(profile)
