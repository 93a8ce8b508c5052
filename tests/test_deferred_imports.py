"""PyG's eager `import torch._dynamo` and `import torch_geometric.datasets` and the devkit's `import
sklearn.metrics` are deferred under the command line: a cf run never runs their code, and whoever uses them
(compiles a model, scores an AUC, loads a PyG dataset) gets the real modules (issue 21, start-up)."""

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
                  "kinds": [type(sys.modules.get(m)).__name__
                            for m in ("torch._dynamo", "sklearn", "sklearn.metrics", "torch_geometric.datasets")]}))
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
import nuscenes.nuscenes
import sklearn
deferred = type(sys.modules["sklearn"]).__name__
version = sklearn.__version__  # a dunder the import did not set: runs the package's code
from sklearn.metrics import roc_auc_score
print(json.dumps({"deferred": deferred, "version": version, "auc": roc_auc_score([0, 1, 1, 0], [0.1, 0.8, 0.5, 0.6]),
                  "devkit": float(nuscenes.nuscenes.sklearn.metrics.pairwise.euclidean_distances([[0, 0]], [[3, 4]])[0, 0]),
                  "kind": type(sys.modules["sklearn"]).__name__}))
datasets = type(sys.modules["torch_geometric.datasets"]).__name__
from torch_geometric.datasets import FakeDataset
graph = FakeDataset(num_graphs=1, avg_num_nodes=5)[0]
print(json.dumps({"deferred": datasets, "nodes": graph.num_nodes,
                  "kind": type(sys.modules["torch_geometric.datasets"]).__name__}))
"""


def _run(code: str, *argv: str, line: int = -1) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return json.loads(out.stdout.strip().splitlines()[line])


def test_a_cf_run_never_runs_dynamo(tmp_path):
    result = _run(CF_RUN, str(tmp_path))
    assert result["code"] == 0
    assert "torch_geometric" in result["modules"] and "torch._dynamo" in result["modules"]
    assert "nuscenes.nuscenes" in result["modules"] and "sklearn.metrics" in result["modules"]
    assert DYNAMO_RAN not in result["modules"] and "scipy.stats" not in result["modules"]
    assert result["kinds"] == ["_DeferredModule"] * 4
    assert "torch_geometric.datasets.planetoid" not in result["modules"]


def test_compiling_a_model_scoring_with_sklearn_or_loading_a_pyg_dataset_gets_the_real_modules():
    out = subprocess.run(
        [sys.executable, "-c", COMPILE], capture_output=True, text=True, check=True, cwd=ROOT
    )
    result, used, datasets = (json.loads(line) for line in out.stdout.strip().splitlines()[-3:])
    assert result["before"] == "_DeferredModule" and result["after"] == "module"
    assert result["compiled"] == "OptimizedModule" and result["recognised"] and result["ran"]
    assert used["deferred"] == "_DeferredModule" and used["version"].count(".") >= 1
    assert used["auc"] == 0.75 and used["devkit"] == 5.0 and used["kind"] == "module"
    assert datasets["deferred"] == "_DeferredModule" and datasets["kind"] == "module"
    assert datasets["nodes"] > 0
