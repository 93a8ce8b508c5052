"""PyG's eager `import torch._dynamo` is deferred under the command line: a cf run never runs dynamo's
code, and a user who compiles a model still gets the real module (issue 21, start-up)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DYNAMO_RAN = "torch._dynamo.convert_frame"  # imported by torch/_dynamo/__init__.py

CF_RUN = """
import json, sys
from xhgp.cli import main
code = main(["cf", "run", "scenarios/examples/identity_edits.yaml", "--no-resim", "--no-figures",
             "--out", sys.argv[1]])
print(json.dumps({"code": code, "modules": sorted(sys.modules),
                  "kind": type(sys.modules.get("torch._dynamo")).__name__}))
"""

COMPILE = """
import json, sys
from xhgp.deferred_imports import defer_heavy_imports
defer_heavy_imports()
import torch, torch_geometric
before = type(sys.modules["torch._dynamo"]).__name__
import torch._inductor.config  # a submodule of a package that imports torch._dynamo's submodules
model = torch.compile(torch.nn.Linear(2, 2))
print(json.dumps({"before": before, "after": type(sys.modules["torch._dynamo"]).__name__,
                  "recognised": torch_geometric.is_torch_instance(model, torch.nn.Linear),
                  "compiled": type(model).__name__, "ran": "torch._dynamo.convert_frame" in sys.modules}))
"""


def _run(code: str, *argv: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_cf_run_never_runs_dynamo(tmp_path):
    result = _run(CF_RUN, str(tmp_path))
    assert result["code"] == 0
    assert "torch_geometric" in result["modules"] and "torch._dynamo" in result["modules"]
    assert DYNAMO_RAN not in result["modules"] and result["kind"] == "_DeferredModule"


def test_compiling_a_model_gets_the_real_module():
    result = _run(COMPILE)
    assert result["before"] == "_DeferredModule" and result["after"] == "module"
    assert result["compiled"] == "OptimizedModule" and result["recognised"] and result["ran"]
