"""YAML configs: generated from the method schemas, checked with the same bounds; bad keys named."""

from __future__ import annotations

from pathlib import Path

import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods import METHODS
from pdmp_cli.core.options import all_params
from pdmp_cli.io.config import default_yaml, load_config, options_markdown
from tests.conftest import REPO

CONFIGS = sorted((REPO / "configs").glob("*.yaml"))


def test_default_yaml_is_generated_from_the_schema() -> None:
    text = (REPO / "configs" / "default.yaml").read_text()
    assert text == default_yaml(), "rerun: python -m pdmp_cli.io.config > configs/default.yaml"


def test_default_yaml_gives_the_built_in_defaults_for_every_method() -> None:
    settings = load_config(str(REPO / "configs" / "default.yaml"))
    assert settings.pop("method") == "rmp"
    assert "period" not in settings  # null: estimated
    for spec in METHODS.values():
        cls = spec.estimator_class()
        own = {k: v for k, v in settings.items() if k in {p.name for p in spec.params}}
        assert cls(**own).resolved_hyperparameters() == cls().resolved_hyperparameters()
    # every option of every method is documented there
    for p in all_params():
        assert f"\n{p.name}: " in (REPO / "configs" / "default.yaml").read_text()


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_bundled_config_loads(path: Path) -> None:
    settings = load_config(str(path))
    spec = METHODS[settings.pop("method", "rmp")]
    settings.pop("period", None)
    own = {k: v for k, v in settings.items() if k in {p.name for p in spec.params}}
    spec.estimator_class()(**own).resolved_hyperparameters()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("n_basis: 0\n", r"key n_basis: expected an integer in \[3, 1000\], got 0"),
        ("alpha_z: 20000\n", r"key alpha_z: expected a number in \(0, 10000\], got 20000"),
        ("alphaz: 3\n", "key alphaz: not an option"),
        ("method: dmp\n", "key method: expected one of rmp, qp"),
        ("period: '2.0'\n", "key period: expected a number"),
        ("n_basis: 50.5\n", "key n_basis: expected an integer"),
        ("amplitude: [1, 2]\n", "key amplitude: expected a number or 3 numbers"),
        ("goal: [2, 0, 0, 0]\n", "key goal: expected mean, identity or a unit quaternion"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("a: [1,\n", "invalid YAML"),
        ("goal: !!python/object/apply:os.system ['true']\n", "invalid YAML"),
        ("n_basis: 30\nn_basis: 40\n", r"key 'n_basis' given twice \(line 2\); give each once"),
        ("period: 1:30\n", "key period: expected a number in .*, got '1:30'"),  # not 90 (base 60)
        ("[" * 100000 + "]" * 100000, "YAML nested too deeply"),
    ],
    ids=lambda v: v[:40] if isinstance(v, str) else v,
)
def test_bad_configs_name_the_key(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        load_config(str(path))
    assert str(err.value).startswith(str(path))


def test_readme_option_table_is_generated_from_the_schema() -> None:
    from tests.conftest import documents

    readme = documents()
    block = readme.split("<!-- fit-options:start -->\n")[1].split("<!-- fit-options:end -->")[0]
    assert block == options_markdown(), "rerun: python -m pdmp_cli.io.config --markdown"


def test_fit_help_lists_every_option_of_the_schema() -> None:
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", "--help"],
        capture_output=True,
        text=True,
        check=True,
        env={"COLUMNS": "200", "PATH": ""},
    ).stdout
    for p in all_params():
        assert p.flag in out
        shown = p.flag_help or p.help  # a flag turning a true default over says what it does
        assert shown.split(":")[0].split(" (")[0] in " ".join(out.split())


def test_yaml_numbers_read_as_before_but_base_60() -> None:
    import yaml

    from pdmp_cli.io.config import _StrictLoader

    for text in (
        "a: 12",
        "a: 1.5",
        "a: -2",
        "a: 2.5e-3",
        "a: 0x1f",
        "a: .inf",
        "a: 1e3",
        "a: 1_000",
    ):
        assert yaml.load(text, Loader=_StrictLoader) == yaml.safe_load(text), text
    assert yaml.load("a: 1:30", Loader=_StrictLoader) == {"a": "1:30"}
    assert yaml.safe_load("a: 1:30") == {"a": 90}  # what PyYAML's own loader does
