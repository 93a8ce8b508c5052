"""The `xhgp` executable exits with its command's status, skipping the interpreter's last cyclic garbage
collection, while atexit handlers and what the command wrote are kept."""

from __future__ import annotations

import gc
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import xhgp.cli

ROOT = Path(__file__).resolve().parents[2]


def test_the_console_script_and_python_m_go_through_run():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["xhgp"] == "xhgp.cli:run"
    assert "run()" in (ROOT / "xhgp" / "cli" / "__main__.py").read_text()


def test_run_exits_with_the_status_of_main_and_freezes_what_is_left(monkeypatch):
    monkeypatch.setattr(xhgp.cli, "main", lambda: 3)
    frozen_before = gc.get_freeze_count()
    try:
        with pytest.raises(SystemExit) as exit_:
            xhgp.cli.run()
        assert exit_.value.code == 3
        assert gc.get_freeze_count() > frozen_before
    finally:
        gc.unfreeze()  # the test process collects as before


def test_atexit_handlers_and_buffered_output_survive_the_frozen_exit(tmp_path):
    marker = tmp_path / "atexit-ran"
    code = (
        "import atexit, pathlib, sys\n"
        "import xhgp.cli\n"
        f"atexit.register(lambda: pathlib.Path({str(marker)!r}).write_text('yes'))\n"
        "def command():\n"
        "    sys.stdout.write('x' * 100000)\n"
        "    return 5\n"
        "xhgp.cli.main = command\n"
        "xhgp.cli.run()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 5, proc.stderr
    assert proc.stdout == "x" * 100000
    assert marker.read_text() == "yes"


def test_a_located_error_still_exits_2_through_the_executable(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: [unclosed\n")
    proc = subprocess.run(
        [sys.executable, "-m", "xhgp.cli", "cf", "check", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert f"{bad}:" in proc.stderr and "Traceback" not in proc.stderr
