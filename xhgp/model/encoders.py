"""GRU encoders of sequences with validity masks: agent histories (5 frames) and lane nodes (20 poses).

A masked step leaves the hidden state unchanged, so right-aligned histories (observed frames last) and
left-aligned lane poses (padding last) are both encoded from their observed steps only.
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.model.rowwise import BLOCK_ROWS, RowLinear, linear, one_blas_thread, padded_rows


class MaskedGRUEncoder(nn.Module):
    """Linear embedding, LeakyReLU, then a GRU over the valid steps only.

    x: [N, T, F] float; mask: [N, T] bool. Returns [N, hidden] (zeros where no step is valid).

    Skipping a masked step is the same as leaving it out of the sequence, so the valid steps are moved to the
    front (in order) and one GRU recursion runs over all rows; each row's state is read after its last valid
    step. In eval mode the recursion is PyTorch's GRU (the parameters of the `nn.GRU` it holds) written
    with row-exact products (`rowwise.linear`), and `encode_jointly` runs several encoders in one
    recursion; training calls the fused `nn.GRU`.
    """

    def __init__(self, in_features: int, embed: int = 16, hidden: int = 32) -> None:
        super().__init__()
        self.embed = RowLinear(in_features, embed)
        self.gru = nn.GRU(embed, hidden, batch_first=True)
        self.hidden = hidden

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return encode_jointly([(self, x, mask)])[0]

    def embedded(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """The embedded steps [N, T, embed], valid steps first (in order)."""
        order = torch.argsort((~mask).to(torch.int8), dim=1, stable=True)
        e = nn.functional.leaky_relu(self.embed(x))
        return torch.gather(e, 1, order.unsqueeze(-1).expand(-1, -1, e.shape[-1]))

    def last_state(self, states: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Each row's state [N, hidden] after its last valid step (zeros without one). states: [N, T, hidden]."""
        length = mask.sum(1)
        last = torch.gather(states, 1, (length - 1).clamp_min(0).view(-1, 1, 1).expand(-1, 1, self.hidden))
        return torch.where((length > 0).unsqueeze(1), last.squeeze(1), 0.0)

    def _load_from_state_dict(self, state_dict: dict, prefix: str, *args, **kwargs) -> None:
        for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):  # checkpoints of the GRUCell version
            old = f"{prefix}cell.{name}"
            if old in state_dict:
                state_dict[f"{prefix}gru.{name}_l0"] = state_dict.pop(old)
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)


def encode_jointly(
    inputs: list[tuple[MaskedGRUEncoder, torch.Tensor, torch.Tensor]],
) -> list[torch.Tensor]:
    """Each (encoder, x [N, T, F], mask [N, T]) encoded: [N, hidden] per input, in order.

    In eval mode all inputs share one recursion (`_joint_recursion`), each row with its own encoder's
    weights, so a row gets the same numbers as encoded alone; in training each encoder runs `nn.GRU`."""
    out: list[torch.Tensor | None] = [None] * len(inputs)
    pending: list[tuple[int, torch.Tensor]] = []  # (input, its input products [N, T, 3 hidden])
    for i, (encoder, x, mask) in enumerate(inputs):
        if x.shape[0] == 0:
            out[i] = x.new_zeros(0, encoder.hidden)
        elif encoder.training:
            out[i] = encoder.last_state(encoder.gru(encoder.embedded(x, mask))[0], mask)
        else:
            gru = encoder.gru
            pending.append((i, linear(encoder.embedded(x, mask), gru.weight_ih_l0, gru.bias_ih_l0)))
    if pending:
        states = _joint_recursion([inputs[i][0].gru for i, _ in pending], [gates for _, gates in pending])
        for (i, _), state in zip(pending, states, strict=True):
            encoder, _, mask = inputs[i]
            out[i] = encoder.last_state(state, mask)
    return out


def _joint_recursion(grus: list[nn.GRU], gates_in: list[torch.Tensor]) -> list[torch.Tensor]:
    """The hidden states after each step, from a zero state, of several GRUs (one hidden size) in one
    recursion. gates_in: per GRU [N_i, T_i, 3 hidden] (the input products, r, z, n). Returns per GRU
    [N_i, T_i, hidden] (a view of step-major storage).

    Row-exact like `rowwise.linear`: each GRU's rows are padded once to whole blocks (the extra rows are
    never read) and every step is one batched product in which each block sees its own GRU's weights.
    The GRUs with the most steps come first, so the rows still stepping are always a prefix and a GRU
    that has finished simply drops out. Gates and states are stored step by step ([T, rows, ...]), so a
    step reads and writes contiguous rows: each new state is written where it is kept and read from there
    by the next step."""
    h_size = grus[0].hidden_size
    order = sorted(range(len(grus)), key=lambda i: -gates_in[i].shape[1])
    rows = [padded_rows(gates_in[i].shape[0]) for i in order]
    steps = [gates_in[i].shape[1] for i in order]
    starts = [sum(rows[:j]) for j in range(len(order))]
    total, horizon = sum(rows), steps[0]
    # Only what a step reads is written: each GRU's rows (real and padding) up to its own last step.
    gates = gates_in[0].new_empty(horizon, total, 3 * h_size)
    for j, i in enumerate(order):
        n = gates_in[i].shape[0]
        gates[: steps[j], starts[j] : starts[j] + n] = gates_in[i].transpose(0, 1)
        gates[: steps[j], starts[j] + n : starts[j] + rows[j]] = 0.0
    weights = torch.cat(
        [
            grus[i].weight_hh_l0.t().unsqueeze(0).expand(rows[j] // BLOCK_ROWS, -1, -1)
            for j, i in enumerate(order)
        ]
    )
    bias = torch.cat([grus[i].bias_hh_l0.expand(rows[j], -1) for j, i in enumerate(order)])
    states = gates.new_empty(horizon, total, h_size)  # states[t, r]: row r after step t, where it steps
    h = gates.new_zeros(total, h_size)
    recording = torch.is_grad_enabled()
    with one_blas_thread():
        for first, last, active in _phases(rows, steps):  # the steps with the same rows stepping
            w, b = weights[: active // BLOCK_ROWS], bias[:active]
            h = h[:active]
            step_gates = gates[first:last, :active].split([2 * h_size, h_size], 2)
            rz_steps, n_steps = (g.unbind(0) for g in step_gates)
            for step, gi_rz, gi_n in zip(range(first, last), rz_steps, n_steps, strict=True):
                hh = torch.bmm(h.view(-1, BLOCK_ROWS, h_size), w).view(active, 3 * h_size) + b
                hh_rz, hh_n = hh.split([2 * h_size, h_size], 1)
                # torch.sigmoid's scalar tail rounds apart from its vectors (rowwise.sigmoid), but `active` is
                # whole blocks of BLOCK_ROWS rows: the tensor has no tail, on either kernel path
                reset, update = torch.sigmoid(gi_rz + hh_rz).chunk(2, 1)
                candidate = torch.tanh(gi_n + reset * hh_n)
                if recording:  # (an explanation's gradients flow through the encoders in eval mode)
                    h = candidate + update * (h - candidate)
                    states[step, :active] = h
                else:
                    h = torch.add(candidate, (h - candidate).mul_(update), out=states[step, :active])
    by_input = {i: j for j, i in enumerate(order)}
    return [
        states[
            : gates_in[i].shape[1], starts[by_input[i]] : starts[by_input[i]] + gates_in[i].shape[0]
        ].transpose(0, 1)
        for i in range(len(grus))
    ]


def _phases(rows: list[int], steps: list[int]) -> list[tuple[int, int, int]]:
    """(first step, end step, rows stepping) of each run of steps with the same rows stepping; `rows` and
    `steps` per GRU, most steps first."""
    ends = sorted(set(steps))
    phases, first = [], 0
    for end in ends:
        phases.append((first, end, sum(r for r, t in zip(rows, steps, strict=True) if t >= end)))
        first = end
    return phases
