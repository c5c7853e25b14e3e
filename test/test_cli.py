"""The `mtaps` command: every subcommand answers --help, and the ROS-free ones never load rclpy."""
import subprocess
import sys

import pytest

from mtaps_ros.cli import COMMANDS

MTAPS = [sys.prefix + "/bin/mtaps"]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_subcommand_has_help(command):
    result = subprocess.run(MTAPS + [command, "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f"usage: mtaps {command}" in result.stdout


@pytest.mark.parametrize("command", ["experiment", "score", "compare", "recover", "fit-teacher"])
def test_ros_free_subcommands_do_not_import_rclpy(command):
    probe = ("import sys\nfrom mtaps_ros import cli\ntry:\n    cli.main([%r, '--help'])\n"
             "except SystemExit:\n    pass\nprint('rclpy' in sys.modules)") % command
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip().splitlines()[-1] == "False"


def test_unknown_subcommand_is_refused():
    result = subprocess.run(MTAPS + ["frobnicate"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "invalid choice" in result.stderr
