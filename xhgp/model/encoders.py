"""GRU encoders of sequences with validity masks: agent histories (5 frames) and lane nodes (20 poses).

A masked step leaves the hidden state unchanged, so right-aligned histories (observed frames last) and
left-aligned lane poses (padding last) are both encoded from their observed steps only.
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.model.rowwise import RowLinear, block_product, linear, one_blas_thread, padded_rows


class MaskedGRUEncoder(nn.Module):
    """Linear embedding, LeakyReLU, then a GRU over the valid steps only.

    x: [N, T, F] float; mask: [N, T] bool. Returns [N, hidden] (zeros where no step is valid).

    Skipping a masked step is the same as leaving it out of the sequence, so the valid steps are moved to the
    front (in order) and one GRU recursion runs over all rows; each row's state is read after its last valid
    step. In eval mode the recursion is PyTorch's GRU (the parameters of the `nn.GRU` it holds) written
    with row-exact products (`rowwise.linear`); training calls the fused `nn.GRU`.
    """

    def __init__(self, in_features: int, embed: int = 16, hidden: int = 32) -> None:
        super().__init__()
        self.embed = RowLinear(in_features, embed)
        self.gru = nn.GRU(embed, hidden, batch_first=True)
        self.hidden = hidden

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if x.shape[0] == 0:
            return x.new_zeros(0, self.hidden)
        order = torch.argsort((~mask).to(torch.int8), dim=1, stable=True)  # valid steps first, in order
        e = nn.functional.leaky_relu(self.embed(x))
        e = torch.gather(e, 1, order.unsqueeze(-1).expand(-1, -1, e.shape[-1]))
        out = self.gru(e)[0] if self.training else self._recursion(e)  # training: the fused kernel
        length = mask.sum(1)
        last = torch.gather(out, 1, (length - 1).clamp_min(0).view(-1, 1, 1).expand(-1, 1, self.hidden))
        return torch.where((length > 0).unsqueeze(1), last.squeeze(1), 0.0)

    def _recursion(self, e: torch.Tensor) -> torch.Tensor:
        """The GRU's hidden state after each step, from a zero state. e: [N, T, embed]. Returns [N, T, hidden].

        Row-exact like `rowwise.linear`, with its padding done once: the state keeps `padded_rows(N)` rows
        for the whole recursion (the extra rows are never read), so a step is one batched product and the
        gate arithmetic, with no padding, slicing or MKL setting of its own."""
        gru, h_size = self.gru, self.hidden
        n = e.shape[0]
        gates_in = linear(e, gru.weight_ih_l0, gru.bias_ih_l0)  # [N, T, 3 hidden]: r, z, n
        rows = padded_rows(n)
        gates_in = torch.cat([gates_in, gates_in.new_zeros(rows - n, *gates_in.shape[1:])])
        h = e.new_zeros(rows, h_size)
        states = []
        with one_blas_thread():
            for step in range(e.shape[1]):
                gi = gates_in[:, step]
                hh = block_product(h, gru.weight_hh_l0) + gru.bias_hh_l0
                reset_update = torch.sigmoid(gi[:, : 2 * h_size] + hh[:, : 2 * h_size])
                reset, update = reset_update[:, :h_size], reset_update[:, h_size:]
                candidate = torch.tanh(gi[:, 2 * h_size :] + reset * hh[:, 2 * h_size :])
                h = candidate + update * (h - candidate)
                states.append(h)
        return torch.stack(states, 1)[:n]

    def _load_from_state_dict(self, state_dict: dict, prefix: str, *args, **kwargs) -> None:
        for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):  # checkpoints of the GRUCell version
            old = f"{prefix}cell.{name}"
            if old in state_dict:
                state_dict[f"{prefix}gru.{name}_l0"] = state_dict.pop(old)
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
