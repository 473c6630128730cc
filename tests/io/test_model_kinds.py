"""Each kind of model file has its own names: an orientation model its ``quaternion_order`` and
errors in radians, an SPD profile its unitless affine-invariant errors and no quaternion order;
an SPD file written with the orientation names still loads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import pdmp_cli as pdmp
from pdmp_cli.core.errors import ModelFormatError
from pdmp_cli.io import model_json

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def spd_file() -> dict:
    model = pdmp.fit(pdmp.read_spd_profile(ROOT / "sample_data" / "stiffness.csv"), method="spd")
    return json.loads(model_json.dumps(model_json.model_from_fit(model)))


def test_an_spd_model_writes_its_own_names(spd_file: dict) -> None:
    assert "quaternion_order" not in spd_file
    d = spd_file["diagnostics"]
    assert d["train_max_error"] < 1e-4 and d["train_rms_error"] <= d["train_max_error"]
    assert "train_max_error_rad" not in d and "train_rms_error_rad" not in d


def test_the_orientation_names_of_an_older_spd_file_are_read(tmp_path: Path, spd_file) -> None:
    old = json.loads(json.dumps(spd_file))
    d = old["diagnostics"]
    d["train_max_error_rad"], d["train_rms_error_rad"] = (
        d.pop("train_max_error"),
        d.pop("train_rms_error"),
    )
    old = {"format": old["format"], "version": 2, "method": "spd", "quaternion_order": "wxyz"} | {
        k: v for k, v in old.items() if k not in ("format", "version", "method")
    }
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    loaded = pdmp.load_model(path)
    pdmp.save_model(loaded, tmp_path / "again.json")
    again = json.loads((tmp_path / "again.json").read_text())
    assert again == spd_file  # written back in the current names, nothing else changed


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (
            lambda m: m.update(quaternion_order="wxyz"),
            "field quaternion_order: a model of method spd",
        ),
        (lambda m: m["diagnostics"].pop("train_rms_error"), "diagnostics.train_rms_error: missing"),
        (
            lambda m: m["diagnostics"].update(train_max_error_rad=0.1),
            "diagnostics.train_max_error_rad: not a field of a model of method spd",
        ),
        (
            lambda m: m["diagnostics"].update(train_rms_error_rad=0.1),
            "diagnostics.train_rms_error_rad: not a field of a model of method spd",
        ),
        (lambda m: m.update(method=["spd"]), "field method: Input should be a valid string"),
        (lambda m: m.update(method={"a": 1}), "field method: Input should be a valid string"),
    ],
)
def test_an_spd_file_with_the_other_kinds_fields_is_refused(spd_file, change, match) -> None:
    """Also a legacy file that mixes the names, or a method that is not a name."""
    bad = json.loads(json.dumps(spd_file))
    change(bad)
    with pytest.raises(ModelFormatError, match=match):
        model_json.loads(json.dumps(bad), "bad.json")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda m: m.pop("quaternion_order"), "field quaternion_order: missing"),
        (
            lambda m: m["diagnostics"].pop("train_max_error_rad"),
            "diagnostics.train_max_error_rad: missing",
        ),
        (
            lambda m: m["diagnostics"].update(train_max_error=0.1),
            "diagnostics.train_max_error: not a field of a model of method rmp",
        ),
        (
            lambda m: m["diagnostics"].update(train_rms_error=0.1),
            "diagnostics.train_rms_error: not a field of a model of method rmp",
        ),
    ],
)
def test_an_orientation_file_needs_its_own_fields(change, match) -> None:
    model = json.loads((ROOT / "tests" / "data" / "wiping_rmp_v1.json").read_text())
    good = model_json.dumps(model_json.loads(json.dumps(model), "v1.json"))
    bad = json.loads(good)
    change(bad)
    with pytest.raises(ModelFormatError, match=match):
        model_json.loads(json.dumps(bad), "bad.json")
