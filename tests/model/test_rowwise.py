"""Row-exact products: a row's result is the same alone, in any number of rows and at any position, and the
layers built on them compute what their PyTorch counterparts compute."""

from __future__ import annotations

import ctypes

import pytest
import torch
from torch import nn

from xhgp.model.decoder import LatentDecoder, PathAttention
from xhgp.model.encoders import MaskedGRUEncoder, encode_jointly
from xhgp.model.rowwise import (
    BLOCK_ROWS,
    _mkl_set_num_threads_local,
    elu,
    fourth_power,
    linear,
    one_blas_thread,
    sigmoid,
    softplus,
)

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path

SHAPES = [(16, 16), (32, 96), (130, 32), (197, 128), (128, 24), (5, 128), (66, 1)]
ROWS = [1, 2, 15, BLOCK_ROWS - 1, BLOCK_ROWS, BLOCK_ROWS + 1, 300, 2000]


@pytest.mark.parametrize(("f_in", "f_out"), SHAPES)
def test_a_row_is_computed_alike_alone_in_any_count_and_at_any_position(f_in, f_out):
    g = torch.Generator().manual_seed(f_in * 1000 + f_out)
    weight, bias = torch.randn(f_out, f_in, generator=g), torch.randn(f_out, generator=g)
    rows = torch.randn(max(ROWS), f_in, generator=g)
    alone = torch.cat([linear(rows[i : i + 1], weight, bias) for i in range(0, max(ROWS), 97)])
    for n in ROWS:
        together = linear(rows[:n], weight, bias)
        picked = list(range(0, n, 97))
        assert torch.equal(together[picked], alone[: len(picked)]), n
        reversed_rows = linear(rows[:n].flip(0), weight, bias).flip(0)
        assert torch.equal(reversed_rows, together), n  # every row moved to another position
    torch.testing.assert_close(
        linear(rows, weight, bias), nn.functional.linear(rows, weight, bias), rtol=1e-5, atol=1e-4
    )


@pytest.mark.parametrize(
    ("function", "reference"),
    [
        (elu, nn.functional.elu),
        (sigmoid, torch.sigmoid),
        (softplus, nn.functional.softplus),
        (fourth_power, lambda x: x**4),
    ],
)
def test_an_element_wise_function_gives_an_element_the_same_value_wherever_it_sits(function, reference):
    x = torch.randn(4099, generator=torch.Generator().manual_seed(0)) * 8.0
    x[:3] = torch.tensor([30.0, -30.0, 0.0])  # softplus' linear part, sigmoid's saturated ends
    whole = function(x)
    one_by_one = torch.cat([function(x[i : i + 1]) for i in range(x.shape[0])])
    assert torch.equal(whole, one_by_one)
    assert torch.equal(function(x[1:])[:-1], whole[1:-1])  # shifted by one
    assert torch.equal(function(x.view(-1, 1).expand(-1, 2)[:, 0]), whole)  # a strided column
    torch.testing.assert_close(whole, reference(x), rtol=2e-6, atol=1e-6)


def test_leading_dimensions_empty_inputs_and_the_plain_path():
    weight = torch.randn(8, 4)
    x = torch.randn(3, 5, 4)
    assert linear(x, weight).shape == (3, 5, 8)
    assert linear(x[:0], weight).shape == (0, 5, 8)
    assert torch.equal(linear(x, weight, exact=False), nn.functional.linear(x, weight))


def test_gradients_flow_through_the_exact_path():
    weight = torch.randn(8, 4, requires_grad=True)
    x = torch.randn(70, 4, requires_grad=True)
    linear(x, weight).sum().backward()
    weight_plain = weight.detach().clone().requires_grad_()
    nn.functional.linear(x.detach(), weight_plain).sum().backward()
    torch.testing.assert_close(weight.grad, weight_plain.grad)


def _thread_local_setting() -> int:
    """MKL's thread-local thread count of this thread (0: none), read by setting it back to itself."""
    setter = _mkl_set_num_threads_local()
    current = setter(ctypes.byref(ctypes.c_int(0)))
    setter(ctypes.byref(ctypes.c_int(current)))
    return current


def test_one_blas_thread_sets_one_thread_and_restores_the_thread_local_setting():
    if _mkl_set_num_threads_local() is None:
        pytest.skip("this torch has no MKL")
    threads = torch.get_num_threads()
    assert _thread_local_setting() == 0
    with one_blas_thread():
        assert _thread_local_setting() == 1
        with one_blas_thread():
            pass
        assert _thread_local_setting() == 1  # the inner block restored the outer one's setting
    assert _thread_local_setting() == 0
    assert torch.get_num_threads() == threads  # torch's own setting is never touched


def test_eval_mode_gru_recursion_is_pytorchs_gru():
    torch.manual_seed(0)
    encoder = MaskedGRUEncoder(6, 16, 32).eval()
    x = torch.randn(40, 7, 6)
    mask = torch.ones(40, 7, dtype=torch.bool)
    with torch.no_grad():
        reference, _ = encoder.gru(nn.functional.leaky_relu(encoder.embed(x)))
        torch.testing.assert_close(encoder(x, mask), reference[:, -1], rtol=1e-5, atol=1e-6)


def test_eval_mode_gru_encodes_a_row_alike_alone_or_among_others():
    """XHGP encodes vehicles and pedestrians in one call: a row's encoding must not see the others."""
    torch.manual_seed(0)
    encoder = MaskedGRUEncoder(6, 16, 32).eval()
    x = torch.randn(131, 5, 6)
    mask = torch.rand(131, 5) > 0.3
    with torch.no_grad():
        together = encoder(x, mask)
        for rows in (slice(0, 1), slice(3, 70), slice(70, 131)):
            assert torch.equal(encoder(x[rows], mask[rows]), together[rows])


def test_encoders_in_one_recursion_give_each_row_what_its_encoder_gives_alone():
    """XHGP runs its lane, agent and focal encoders (20, 5 and 5 steps) in one recursion."""
    torch.manual_seed(1)
    lanes, agents, focal = (
        MaskedGRUEncoder(7, 16, 32),
        MaskedGRUEncoder(6, 16, 32),
        MaskedGRUEncoder(5, 16, 32),
    )
    inputs = [
        (lanes, torch.randn(70, 20, 7), torch.rand(70, 20) > 0.2),
        (agents, torch.randn(9, 5, 6), torch.rand(9, 5) > 0.4),
        (focal, torch.randn(1, 5, 5), torch.ones(1, 5, dtype=torch.bool)),
        (agents, torch.randn(0, 5, 6), torch.ones(0, 5, dtype=torch.bool)),
    ]
    for module in (lanes, agents, focal):
        module.eval()
    with torch.no_grad():
        together = encode_jointly(inputs)
        for (encoder, x, mask), joint in zip(inputs, together, strict=True):
            assert torch.equal(encoder(x, mask), joint)
            for rows in (slice(0, 1), slice(2, 66)):
                assert torch.equal(encoder(x[rows], mask[rows]), joint[rows])
    for module in (lanes, agents, focal):
        module.train()
    with torch.no_grad():
        fused = encode_jointly(inputs)  # training mode: each encoder's own fused nn.GRU
    for joint, reference in zip(together, fused, strict=True):
        torch.testing.assert_close(joint, reference, rtol=1e-5, atol=1e-6)


def _paths_of_three_graphs(count: int, generator: torch.Generator) -> tuple[torch.Tensor, ...]:
    """(focal [3, 12], nodes [20, 8], node_graph [20], sequences [count, 6], path_graph [count]): each path
    visits nodes of its own graph, with padding; path 2 has no node at all."""
    focal, nodes = torch.randn(3, 12, generator=generator), torch.randn(20, 8, generator=generator)
    node_graph = torch.tensor([0] * 7 + [1] * 5 + [2] * 8)
    path_graph = torch.arange(count) % 3
    first = torch.tensor([0, 7, 12])[path_graph]
    size = torch.tensor([7, 5, 8])[path_graph]
    sequences = first[:, None] + (torch.rand(count, 6, generator=generator) * size[:, None]).long()
    sequences[torch.rand(count, 6, generator=generator) > 0.6] = -1
    sequences[2] = -1  # a path with no node attends to one zero node
    return focal, nodes, node_graph, sequences, path_graph


@pytest.mark.parametrize("training", [False, True])
def test_path_attention_is_pgps_layers_then_pytorchs_multihead_attention(training):
    torch.manual_seed(0)
    attention = PathAttention(focal=12, node=8, size=32, heads=4, max_steps=6).train(training)
    for count in (9, 40):  # fewer paths than (node, step) rows, then more: scored per path, then per node
        focal, nodes, node_graph, sequences, path_graph = _paths_of_three_graphs(
            count, torch.Generator().manual_seed(count)
        )
        with torch.no_grad():
            context, weights = attention(focal, nodes, sequences, path_graph, node_graph)
            padding = sequences < 0
            padding[2, 0] = False
            path_nodes = torch.where((sequences < 0).unsqueeze(-1), 0.0, nodes[sequences.clamp_min(0)])
            x = path_nodes + attention.pe[:6]
            expected, expected_weights = attention.attention(
                attention.query(focal[path_graph]).unsqueeze(1),
                attention.key(x),
                attention.value(x),
                key_padding_mask=padding,
            )
        torch.testing.assert_close(context, expected.squeeze(1), rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(weights, expected_weights.squeeze(1), rtol=1e-4, atol=1e-5)


def test_path_attention_scored_per_node_or_per_path_gives_the_same_numbers():
    """Many paths are scored once per (node, step) and gathered, few paths one by one: the same numbers,
    so a path's context does not depend on how many others share the batch."""
    torch.manual_seed(1)
    attention = PathAttention(focal=12, node=8, size=32, heads=4, max_steps=6).eval()
    focal, nodes, node_graph, sequences, path_graph = _paths_of_three_graphs(
        200, torch.Generator().manual_seed(5)
    )
    with torch.no_grad():
        many = attention(focal, nodes, sequences, path_graph, node_graph)  # 200 paths > 20 nodes + 3
        for rows in (slice(0, 9), slice(2, 3), slice(100, 112)):  # at most 23 paths: per path
            few = attention(focal, nodes, sequences[rows], path_graph[rows], node_graph)
            assert torch.equal(few[0], many[0][rows]) and torch.equal(few[1], many[1][rows])


def test_the_decoder_is_its_mlp_on_the_concatenation():
    torch.manual_seed(0)
    decoder = LatentDecoder(context=20, latent=5).eval()
    context, z = torch.randn(4, 20), torch.randn(30, 5)
    path = torch.randint(0, 4, (30,))
    with torch.no_grad():
        expected = decoder.mlp(torch.cat([context[path], z], -1)).view(-1, 12, 2)
        torch.testing.assert_close(decoder(context, path, z), expected, rtol=1e-5, atol=1e-5)
