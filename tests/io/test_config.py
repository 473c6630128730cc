"""YAML configs: the documented defaults are the code's defaults; bad keys are named."""

from __future__ import annotations

from pathlib import Path

import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.qp import QpDmp
from pdmp_cli.core.rmp import RmpDmp
from pdmp_cli.io.config import FitConfig, load_config
from tests.conftest import REPO

CONFIGS = sorted((REPO / "configs").glob("*.yaml"))


def test_default_yaml_matches_the_built_in_defaults() -> None:
    cfg = load_config(str(REPO / "configs" / "default.yaml"))
    assert set(cfg.model_dump()) == set(FitConfig.model_fields)  # documents every key
    assert cfg.method == "rmp" and cfg.period is None
    settings = cfg.model_dump(exclude_none=True, exclude={"method", "period"})
    assert RmpDmp(**settings).resolved_hyperparameters() == RmpDmp().resolved_hyperparameters()
    assert QpDmp(**settings).resolved_hyperparameters() == QpDmp().resolved_hyperparameters()


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_bundled_config_loads(path: Path) -> None:
    cfg = load_config(str(path))
    cls = QpDmp if cfg.method == "qp" else RmpDmp
    cls(
        **cfg.model_dump(exclude_none=True, exclude={"method", "period"})
    ).resolved_hyperparameters()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("n_basis: 0\n", "key n_basis"),
        ("alphaz: 3\n", "key alphaz"),
        ("method: dmp\n", "key method"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("a: [1,\n", "invalid YAML"),
        ("goal: !!python/object/apply:os.system ['true']\n", "invalid YAML"),
    ],
)
def test_bad_configs_name_the_key(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        load_config(str(path))
    assert str(err.value).startswith(str(path))
