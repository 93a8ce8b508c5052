"""Training with torchrun: two CPU processes (gloo) give the same loss-curve shape as one process."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import yaml

CONFIG = {
    "train_split": "mini_train",
    "val_split": "mini_val",
    "limit_train": 96,
    "limit_val": 16,
    "epochs": 3,
    "batch_size": 16,
    "lr": 0.003,
    "workers": 1,
    "seed": 0,
    "model": {"samples_train": 16, "samples_eval": 24},
}


def _run(args, cwd, env):
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]


@pytest.mark.slow  # two training processes under torchrun (15 s)
def test_two_gloo_processes_train_like_one(demo_cache, tmp_path):
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(CONFIG))
    env = {**os.environ, "XHGP_CACHE": str(demo_cache), "OMP_NUM_THREADS": "1"}
    _run(
        [sys.executable, "-m", "xhgp.cli", "train", "--config", "c.yaml", "--out", "one", "--quiet"],
        tmp_path,
        env,
    )
    _run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc_per_node",
            "2",
            "-m",
            "xhgp.cli",
            "train",
            "--config",
            "c.yaml",
            "--out",
            "two",
            "--quiet",
        ],
        tmp_path,
        env,
    )
    one = json.loads((tmp_path / "one" / "log.json").read_text())
    two = json.loads((tmp_path / "two" / "log.json").read_text())
    assert [r["epoch"] for r in two] == [1, 2, 3]
    for rows in (one, two):
        losses = [r["train_min_ade"] for r in rows]
        assert losses[-1] < losses[0]  # both curves fall
    for a, b in zip(one, two, strict=True):
        assert 0.5 < b["train_min_ade"] / a["train_min_ade"] < 2.0  # and stay close epoch by epoch
    assert (tmp_path / "two" / "best.pt").is_file()
