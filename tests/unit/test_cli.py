import subprocess
import sys

import pytest
from legofn.cli import COMMANDS, main


def test_version_from_core_matches_package():
    import legofn
    from legofn import _core

    assert _core.version() == legofn.__version__


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_example(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "example" in out.lower()


def test_module_entry_point_runs():
    r = subprocess.run(
        [sys.executable, "-m", "legofn", "--version"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "0.1.0" in r.stdout


def test_simulate_offers_every_named_scenario():
    from legofn.commands import simulate
    from legofn.sim import scenarios

    missing = set(scenarios.SCENARIOS) - set(simulate.SCENARIOS)
    assert not missing, f"legofn simulate --scenario lacks {sorted(missing)}"
