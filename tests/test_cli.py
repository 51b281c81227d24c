import subprocess
import sys

import pytest

from footfall.cli import COMMANDS, main


def test_help_lists_every_command(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out


def test_unknown_command_exits_2(capsys):
    assert main(["no-such-command"]) == 2
    assert "unknown command 'no-such-command'" in capsys.readouterr().err


def test_console_script_runs_as_module():
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "--help"], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0
    assert "solve" in result.stdout


def test_help_shows_real_defaults_but_not_none_or_false(capsys):
    with pytest.raises(SystemExit):
        main(["reconstruct", "--help"])
    out = capsys.readouterr().out
    assert "(default: 100.0)" in out  # --rate
    assert "(default: None)" not in out
    assert "(default: False)" not in out


@pytest.mark.parametrize("command", ["client", "reconstruct", "eval"])
def test_help_of_the_avatar_commands_does_not_load_the_avatar(command):
    # their --help is read before anything runs: the solver, the body and scipy
    # are imported only when the command does its work
    code = (
        "import sys\n"
        "from footfall.cli import main\n"
        "try:\n"
        f"    main([{command!r}, '--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = [m for m in ('footfall.client.avatar', 'footfall.solver.planner', 'scipy')\n"
        "         if m in sys.modules]\n"
        "print('loaded:' + ','.join(heavy))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60, check=True)
    assert result.stdout.splitlines()[-1] == "loaded:"
