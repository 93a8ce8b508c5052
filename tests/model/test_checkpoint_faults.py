"""A damaged or foreign checkpoint is one clear error (UserError), never a traceback or a huge allocation."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from xhgp.errors import UserError
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.names import DEFAULT_CHECKPOINT_NAME


@pytest.fixture(scope="module")
def record():
    return torch.load(SHIPPED_CHECKPOINT, weights_only=True)


def _damaged(tmp_path, record, change) -> str:
    bad = {**record, "state_dict": dict(record["state_dict"]), "model_config": dict(record["model_config"])}
    change(bad)
    path = tmp_path / "bad.pt"
    torch.save(bad, path)
    with pytest.raises(UserError) as exc:
        load_checkpoint(path)
    return str(exc.value)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: r.pop("model_config"), "no model configuration"),
        (lambda r: r.pop("state_dict"), "'state_dict' is NoneType"),
        (lambda r: r.update(state_dict=[1, 2, 3]), "'state_dict' is list"),
        (lambda r: r.update(state_dict=None), "'state_dict' is NoneType"),
        (lambda r: r["model_config"].update(hidden=2**40), "implausibly large"),
        (lambda r: r["model_config"].update(hidden="32"), "model setting hidden is '32'"),
        (lambda r: r["model_config"].update(colour="red"), "unknown model settings ['colour']"),
        (lambda r: r["model_config"].update(path_heads=5), "must be a multiple of path_heads"),
        (
            lambda r: r["state_dict"].update({"decoder.mlp.0.bias": torch.full((128,), float("nan"))}),
            "NaN or infinite weights in decoder.mlp.0.bias",
        ),
        (lambda r: r["model_config"].update(hidden=16), "does not fit its model configuration: other shapes"),
        (lambda r: r["state_dict"].pop("decoder.mlp.0.bias"), "missing decoder.mlp.0.bias"),
        (lambda r: r.update(format=7), "has format 7"),
    ],
)
def test_damaged_checkpoints_are_named_errors(change, message, record, tmp_path):
    assert message in _damaged(tmp_path, record, change)


def test_garbage_and_pickles_are_refused(tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x80\x04not a zip at all")
    with pytest.raises(UserError, match="unreadable or not a plain checkpoint"):
        load_checkpoint(junk)

    class Evil:
        def __reduce__(self):
            return (print, ("this must never run",))

    evil = tmp_path / "evil.pt"
    torch.save({"format": 1, "payload": Evil()}, evil)
    with pytest.raises(UserError, match="unreadable or not a plain checkpoint"):
        load_checkpoint(evil)


def test_a_shipped_checkpoint_is_found_by_its_name(tmp_path, monkeypatch):
    from xhgp.model.checkpoint import resolve_checkpoint, shipped_checkpoints

    names = shipped_checkpoints()
    assert names[DEFAULT_CHECKPOINT_NAME] == SHIPPED_CHECKPOINT and "xhgp-town" in names
    for name, path in names.items():
        assert resolve_checkpoint(name) == path
    monkeypatch.chdir(tmp_path)
    (tmp_path / "xhgp-town").write_bytes(b"")  # a file of that name here wins: a path is never reinterpreted
    assert resolve_checkpoint("xhgp-town") == Path("xhgp-town")
    assert resolve_checkpoint("no-such-checkpoint") == Path("no-such-checkpoint")  # loading it says not found
