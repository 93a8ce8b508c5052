"""The explanation methods' heavy dependencies load when a method is first used, not with the runner."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_a_run_that_explains_nothing_does_not_import_captum():
    code = (
        "import sys, runner.single.run, xhgp.explain\n"
        "print('captum' in sys.modules, 'xhgp.explain.gnn_explainer' in sys.modules)\n"
        "from xhgp.explain.registry import METHODS\n"
        "assert set(METHODS) == {'attention', 'gnnexplainer', 'ig'}\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
