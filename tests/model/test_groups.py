"""`group_softmax` and `group_sum` give PyG's `softmax` and `scatter(reduce="sum")` bit for bit, gradients too."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.utils import scatter, softmax

from xhgp.model.groups import group_softmax, group_sum


@pytest.mark.parametrize("edges, groups", [(1, 1), (37, 12), (300, 80), (3000, 3100)])
def test_the_numbers_and_gradients_are_pygs(edges, groups):
    g = torch.Generator().manual_seed(edges)
    group = torch.randint(0, groups, (edges,), generator=g)  # some groups empty when edges < groups
    scores = (torch.randn(edges, generator=g) * 30).requires_grad_()
    rows = torch.randn(edges, 32, generator=g).requires_grad_()

    ours, theirs = group_softmax(scores, group, groups), softmax(scores, group, None, groups)
    assert torch.equal(ours, theirs)
    summed, expected = group_sum(rows, group, groups), scatter(rows, group, 0, groups, reduce="sum")
    assert summed.shape == (groups, 32) and torch.equal(summed, expected)

    weights = torch.randn(edges, generator=g)
    (grad_ours,) = torch.autograd.grad((ours * weights).sum(), scores)
    (grad_theirs,) = torch.autograd.grad((theirs * weights).sum(), scores)
    assert torch.equal(grad_ours, grad_theirs)
    (grad_ours,) = torch.autograd.grad(summed.sum(), rows)
    assert torch.equal(grad_ours, torch.ones_like(rows))


def test_each_group_sums_to_one():
    group = torch.tensor([2, 0, 2, 2, 0])
    p = group_softmax(torch.tensor([1.0, -3.0, 0.5, 800.0, -3.0]), group, 4)
    assert torch.allclose(torch.zeros(4).index_add(0, group, p)[[0, 2]], torch.ones(2))
    assert torch.isfinite(p).all() and p[3] == pytest.approx(1.0)
