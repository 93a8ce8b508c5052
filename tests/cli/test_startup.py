"""The command line starts light: building the parser (what `xhgp --help` and every usage error run)
imports none of the heavy libraries; each command imports what it needs when it runs (issue 21)."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = (
    "torch",
    "torch_geometric",
    "nuscenes",
    "sklearn",
    "matplotlib",
    "scipy",
    "shapely",
    "numpy",
    "libsumo",
    "jsonschema",
    "yaml",
    "xhgp.synth.pipeline",
    "xhgp.model",
    "dsl.compiler",
    "runner.single.run",
)

PROBE = """
import json, sys
from xhgp.cli import build_parser
build_parser()
try:
    build_parser().parse_args(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(sys.modules)))
"""


def _modules_after(*argv: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_the_parser_imports_no_heavy_module():
    loaded = _modules_after()
    assert [m for m in HEAVY if m in loaded] == []


def test_help_of_every_command_group_imports_no_heavy_module():
    for argv in (
        ["--help"],
        ["cf", "--help"],
        ["cf", "study", "--help"],
        ["cf", "search", "--help"],
        ["train", "--help"],
        ["synth", "--help"],
    ):
        loaded = _modules_after(*argv)
        assert [m for m in HEAVY if m in loaded] == [], argv
