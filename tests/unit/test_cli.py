import subprocess
import sys

from design.cli import main


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "symrotor" in capsys.readouterr().out


def test_help_lists_commands():
    out = subprocess.run([sys.executable, "-m", "design.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "usage: symrotor" in out


def test_every_subcommand_has_help(capsys):
    import pytest

    expected = {"modes", "trim", "sweep", "linearize", "floquet", "campbell", "study", "tune",
                "demo"}
    from design.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert expected <= set(sub.choices)
    for name in expected:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
        assert f"usage: symrotor {name}" in capsys.readouterr().out


def test_python_m_design_cli_prints_its_json_on_stdout():
    """``python -m design.cli`` (this module as __main__, a second copy beside the one
    the commands import) writes the --json document on stdout, as ``symrotor`` does;
    before, it landed on stderr. A one-speed Campbell sweep in hover: cheap."""
    import json

    run = subprocess.run([sys.executable, "-m", "design.cli", "campbell", "--speeds",
                          "0:0:10", "--json"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    assert doc and "{" not in run.stderr, run.stderr
