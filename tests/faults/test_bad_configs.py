"""Scenario 12, bad configs: every file of the broken corpus is refused with the key path, exit 2.

The corpus (``tests/faults/configs``, listed in ``manifest.yaml`` with the text each error
must contain) covers wrong types, ranges, unknown keys, missing and null sections, invalid
YAML, an empty file, binary garbage and a Python object tag. Each broken file is one
defect away from ``valid_base.yaml``, which loads, so the defect is what is refused.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from daemon.cli import main as teleopd
from daemon.config import ConfigError, load_config

pytestmark = pytest.mark.faults

CORPUS = Path(__file__).parent / "configs"
MANIFEST: dict[str, dict[str, str]] = yaml.safe_load((CORPUS / "manifest.yaml").read_text())
BROKEN = sorted(MANIFEST)


def test_corpus_is_complete_and_its_base_is_valid() -> None:
    """At least 30 broken files, each listed once, and the base they derive from loads."""
    files = {p.name for p in CORPUS.glob("*.yaml")} - {"manifest.yaml", "valid_base.yaml"}
    assert files == set(MANIFEST)
    assert len(files) >= 30
    cfg = load_config(CORPUS / "valid_base.yaml")
    assert cfg.control.rate_hz == 50.0


@pytest.mark.parametrize("name", BROKEN)
def test_loader_names_the_key(name: str) -> None:
    """load_config raises ConfigError (a ValueError) whose message carries the key path."""
    with pytest.raises(ConfigError) as caught:
        load_config(CORPUS / name)
    assert MANIFEST[name]["expect"] in str(caught.value)


@pytest.mark.parametrize("name", BROKEN)
def test_check_config_exits_2_with_the_key_path(name: str, capsys: pytest.CaptureFixture) -> None:
    """`teleopd check-config FILE` exits 2, says why on stderr and prints no resolved config."""
    code = teleopd(["check-config", str(CORPUS / name)])
    out, err = capsys.readouterr()
    assert code == 2
    assert MANIFEST[name]["expect"] in err
    assert out == ""
