"""``gslbench --version`` names the installed distribution's version."""

from __future__ import annotations

from importlib.metadata import version

import pytest

from gslbench.benchmark.cli.main import main


def test_version_prints_the_installed_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"gslbench {version('gslbench')}\n"
