"""Every shipped checkpoint (the default and the named ones, MODEL.md) loads safely and predicts a demo
sample."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.loader import DataLoader

from xhgp.graph import build_heterograph
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint, shipped_checkpoints
from xhgp.model.streams import SampleStreams

MAX_BYTES = 5 * 1024 * 1024


def test_the_default_checkpoint_is_shipped():
    if not SHIPPED_CHECKPOINT.is_file():
        pytest.fail(f"{SHIPPED_CHECKPOINT} is missing: it is part of the repository (see MODEL.md)")
    assert len(shipped_checkpoints()) >= 2  # the default and the counterfactual-trained one


@pytest.mark.parametrize("name", sorted(shipped_checkpoints()))
def test_shipped_checkpoint_is_within_budget_and_predicts_a_demo_sample(name, demo_extractor, demo_tokens):
    path = shipped_checkpoints()[name]
    assert path.stat().st_size <= MAX_BYTES
    model, record = load_checkpoint(path)  # weights_only=True inside
    graphs = [build_heterograph(demo_extractor.scene(t)) for t in demo_tokens[::100][:16]]
    batch = next(iter(DataLoader(graphs, batch_size=len(graphs))))
    with torch.no_grad():
        streams = [SampleStreams.for_tokens(0, batch.token) for _ in range(2)]
        a, b = model(batch, streams[0]), model(batch, streams[1])
    assert a.modes.shape == (len(graphs), 10, 12, 2) and torch.isfinite(a.modes).all()
    torch.testing.assert_close(a.probabilities.sum(1), torch.ones(len(graphs)))
    torch.testing.assert_close(a.modes, b.modes, rtol=0, atol=0)
    # trained: the best of 10 modes is near the recorded future (an untrained model scored 6.9 m here)
    min_ade = (a.modes - batch.y[:, None]).norm(dim=-1).mean(-1).min(-1).values.mean()
    assert min_ade < 3.0
    assert record["best"]["val_min_ade_5"] > 0
