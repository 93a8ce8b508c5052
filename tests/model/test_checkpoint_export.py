"""Exporting a training checkpoint for shipping: the weights and the row of its epoch, nothing to resume with."""

from __future__ import annotations

import pytest
import torch

from xhgp.errors import UserError
from xhgp.model.checkpoint import export_checkpoint, load_checkpoint, save_checkpoint
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP


def _last_pt(path, epochs=3):
    """A last.pt as xhgp train writes it after `epochs` epochs: `epoch` its loop index, rows from 1."""
    torch.manual_seed(0)
    model = XHGP(ModelConfig(hidden=8, path_attention=16, path_heads=2))
    rows = [{"epoch": e, "val_minADE_5": 2.0 - 0.1 * e} for e in range(1, epochs + 1)]
    optimiser = torch.optim.AdamW(model.parameters())
    save_checkpoint(
        path,
        model,
        epoch=epochs - 1,
        best=rows[0],
        rows=rows,
        optimiser=optimiser.state_dict(),
        train_config={},
    )
    return model


def test_an_exported_last_epoch_keeps_its_weights_and_its_own_row(tmp_path):
    model = _last_pt(tmp_path / "last.pt")
    export_checkpoint(tmp_path / "last.pt", tmp_path / "ship.pt", "the last epoch, fixed in advance")
    record = torch.load(tmp_path / "ship.pt", weights_only=True)
    assert {"optimiser", "rows", "scheduler", "generator"}.isdisjoint(record)
    assert record["epoch"] == 2 and record["best"] == {"epoch": 3, "val_minADE_5": pytest.approx(1.7)}
    assert record["selected_by"] == "the last epoch, fixed in advance"
    exported, _ = load_checkpoint(tmp_path / "ship.pt")
    for name, tensor in model.state_dict().items():
        assert torch.equal(exported.state_dict()[name], tensor), name
    assert (tmp_path / "ship.pt").stat().st_size < (tmp_path / "last.pt").stat().st_size


def test_a_checkpoint_without_the_row_of_its_epoch_is_refused(tmp_path):
    model = XHGP(ModelConfig(hidden=8, path_attention=16, path_heads=2))
    save_checkpoint(tmp_path / "odd.pt", model, epoch=5, best={"epoch": 2})
    with pytest.raises(UserError, match="no logged row for its epoch 6"):
        export_checkpoint(tmp_path / "odd.pt", tmp_path / "ship.pt", "last")
    assert not (tmp_path / "ship.pt").exists()


def test_the_last_pt_of_a_training_run_exports_with_its_last_logged_row(demo_cache, tmp_path):
    import json

    from tests.training.test_training import QUICK
    from xhgp.training.train import train

    train(QUICK, tmp_path / "run", progress=False)
    logged = json.loads((tmp_path / "run" / "log.json").read_text())
    export_checkpoint(tmp_path / "run" / "last.pt", tmp_path / "ship.pt", "last")
    record = torch.load(tmp_path / "ship.pt", weights_only=True)
    assert record["best"]["epoch"] == QUICK.epochs  # the row of the epoch whose weights these are
    assert record["best"]["val_minADE_5"] == pytest.approx(logged[-1]["val_minADE_5"])
