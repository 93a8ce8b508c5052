"""`train_only`: a fine-tune that trains some parameters (by name prefix) and leaves the rest as they start."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from tests.training.test_training import QUICK
from xhgp.errors import UserError
from xhgp.model.checkpoint import load_checkpoint, save_checkpoint
from xhgp.model.xhgp import XHGP
from xhgp.training.config import load_train_config
from xhgp.training.train import train

MOVING = replace(QUICK.model, decoder="yielding", follow="binding", leader_motion="predicted")


def fine_tuned(tmp_path, model, train_only: str) -> tuple[XHGP, XHGP]:
    """(a fresh `MOVING` model, then one epoch of QUICK from it with `model`'s config training only the
    parameters named `train_only`)."""
    torch.manual_seed(0)
    start = XHGP(MOVING)
    save_checkpoint(tmp_path / "start.pt", start, epoch=0)
    run = replace(
        QUICK,
        epochs=1,
        model=model,
        init_checkpoint=str(tmp_path / "start.pt"),
        train_only=(train_only,),
        leader_motion_weight=1.0,
    )
    train(run, tmp_path / "run", progress=False)
    return start, load_checkpoint(tmp_path / "run" / "last.pt")[0]


def test_only_the_named_parameters_move(demo_cache, tmp_path):
    start, after = fine_tuned(tmp_path, MOVING, "decoder.leader_motion")
    moved = {k for k, v in after.state_dict().items() if not torch.equal(v, start.state_dict()[k])}
    assert moved and all(k.startswith("decoder.leader_motion.") for k in moved)


@pytest.mark.parametrize(
    ("field", "head", "starts_at_nought"),
    [
        ("leader_sees_walkers", "decoder.walker_ahead", "decoder.walker_ahead.mlp.2.bias"),
        ("decoder_sees_leaders", "decoder.leader_context", "decoder.leader_context.layer.weight"),
    ],
)
def test_a_fine_tune_grows_a_head_onto_a_checkpoint_without_it_and_trains_only_it(
    demo_cache, tmp_path, field, head, starts_at_nought
):
    start, after = fine_tuned(tmp_path, replace(MOVING, **{field: True}), head)
    kept = {k: v for k, v in after.state_dict().items() if not k.startswith(head + ".")}
    assert kept.keys() == start.state_dict().keys()
    assert all(torch.equal(v, start.state_dict()[k]) for k, v in kept.items())
    assert after.state_dict()[starts_at_nought].abs().max().item() > 0


def test_a_prefix_that_names_no_parameter_is_refused_with_the_parts_there_are(demo_cache, tmp_path):
    with pytest.raises(UserError, match=r"train_only: decoder\.wings names no parameter.*decoder\.mlp"):
        train(replace(QUICK, train_only=("decoder.wings",)), tmp_path, progress=False)


def test_train_only_takes_a_name_or_a_list_of_names(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("train_only: decoder.leader_motion\n")
    assert load_train_config(config).train_only == ("decoder.leader_motion",)
    config.write_text("train_only: [decoder.leader_motion, policy]\n")
    assert load_train_config(config).train_only == ("decoder.leader_motion", "policy")
    config.write_text("train_only: 3\n")
    with pytest.raises(UserError, match="train_only must be a name or a list of names"):
        load_train_config(config)
