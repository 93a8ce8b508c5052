"""The batched building blocks give the same results as the plain per-row / per-graph computation."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from xhgp.model.encoders import MaskedGRUEncoder
from xhgp.model.sampler import sample_traversals, unique_traversals
from xhgp.model.streams import SampleStreams, categorical, last_positive

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


def test_gru_encoder_skips_masked_steps_including_gaps():
    torch.manual_seed(0)
    encoder = MaskedGRUEncoder(6, 16, 32)
    x = torch.randn(40, 7, 6)
    mask = torch.rand(40, 7) > 0.4  # gaps anywhere, and some rows with no valid step
    mask[0] = False
    cell = nn.GRUCell(16, 32)
    cell.load_state_dict(
        {k[len("gru.") : -len("_l0")]: v for k, v in encoder.state_dict().items() if k.startswith("gru.")}
    )
    h = torch.zeros(40, 32)
    e = nn.functional.leaky_relu(encoder.embed(x))
    for t in range(7):
        h = torch.where(mask[:, t : t + 1], cell(e[:, t], h), h)
    assert torch.allclose(encoder(x, mask), h, atol=1e-6)
    assert torch.equal(encoder(x, mask)[0], torch.zeros(32))


def test_gru_encoder_loads_checkpoints_of_the_gru_cell_version():
    encoder = MaskedGRUEncoder(6, 16, 32)
    old = {
        k.replace("gru.", "cell.").replace("_l0", ""): torch.full_like(v, 0.5)
        for k, v in encoder.state_dict().items()
    }
    encoder.load_state_dict(old)
    assert torch.equal(encoder.gru.weight_hh_l0, torch.full((96, 32), 0.5))


@pytest.mark.parametrize(
    ("high", "steps"),
    [(4, 6), (3000, 15), (2**40, 3)],  # one packed key; several (batch-sized node indices); one column each
)
def test_unique_traversals_match_torch_unique_per_graph(high, steps):
    seq = torch.randint(-1, high, (5, 300, steps), generator=torch.Generator().manual_seed(0))
    seq[:, ::2, steps // 2 :] = seq[:, 1::2, steps // 2 :]  # shared tails: rows that differ only early
    seq[:, :100] = seq[:, 100:200]  # duplicates
    paths = unique_traversals(seq)
    for b in range(5):
        expected, counts = torch.unique(seq[b], dim=0, return_counts=True)
        mine, mine_counts = paths.of_graph(b)
        assert torch.equal(mine, expected) and torch.equal(mine_counts, counts)
        assert torch.equal(paths.sequences[paths.inverse[b]], seq[b])
    assert int(paths.counts.sum()) == 5 * 300


def test_traversals_start_on_init_nodes_and_follow_the_options():
    # graph 0: nodes 0-2, a chain 0 -> 1 -> 2 -> goal, starts on 1; graph 1: nodes 3-4 with no init node
    # (starts on its first node, 3); graph 2: no lane node at all.
    lane_batch = torch.tensor([0, 0, 0, 1, 1])
    init = torch.tensor([False, True, False, False, False])
    dest = torch.tensor([[1, -1], [2, -1], [-2, -1], [4, -1], [-2, -1]])
    prob = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    seq, has_start = sample_traversals(
        init, lane_batch, 3, dest, prob, 8, 4, SampleStreams.for_tokens(0, ["a", "b", "c"])
    )
    assert has_start.tolist() == [True, True, False]
    assert torch.equal(seq[0], torch.tensor([1, 2, -1, -1]).expand(8, 4))
    assert torch.equal(seq[1], torch.tensor([3, 4, -1, -1]).expand(8, 4))
    assert torch.all(seq[2] == -1)


def test_categorical_follows_the_weights_and_never_picks_a_zero_weight_option():
    weights = torch.tensor([[0.0, 1.0, 0.0, 3.0]]).expand(20000, 4)
    u = torch.rand(20000, generator=torch.Generator().manual_seed(0))
    picks = categorical(weights, u)
    counts = torch.bincount(picks, minlength=4).float() / 20000
    assert counts[0] == 0 and counts[2] == 0
    assert abs(counts[1] - 0.25) < 0.01 and abs(counts[3] - 0.75) < 0.01
    edge = categorical(torch.tensor([[0.5, 0.5, 0.0]]), torch.tensor([0.9999999]))
    assert edge.item() == 1  # rounding at the top never falls onto the zero-weight padding


def test_categorical_draws_the_same_when_told_each_rows_last_positive_option():
    g = torch.Generator().manual_seed(1)
    weights = torch.rand(5000, 7, generator=g) ** 4 + 1e-12
    u = torch.rand(5000, generator=g)
    u[:10] = 0.9999999  # at the top, where rounding could reach past the last option
    assert torch.equal(categorical(weights, u, last=6), categorical(weights, u))
    weights[::3, 4:] = 0.0  # padding: zero options at the end of some rows
    weights[1::3, 2] = 0.0
    last = last_positive(weights)
    assert last[::3].eq(3).all() and last[1::3].eq(6).all()
    assert torch.equal(categorical(weights, u, last), categorical(weights, u))


def test_sample_streams_depend_on_seed_and_token_only():
    a = SampleStreams.for_tokens(3, ["x", "y"]).uniform(5)
    b = SampleStreams.for_tokens(3, ["y"]).uniform(5)
    c = SampleStreams.for_tokens(4, ["y"]).uniform(5)
    assert torch.equal(a[1], b[0]) and not torch.equal(b, c)
