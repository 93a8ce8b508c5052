"""One random stream per sample, so that a sample's prediction depends on its graph and its seed only.

Every random draw of a forward (start nodes, policy steps, decoder latents, k-means seeding) is taken from
the generator of the sample it belongs to, always in the same order and with the same shapes, so a sample
alone, first or last in a batch gets the same numbers. The batched kernels stay: each sample's uniforms are
drawn into one row of a tensor, and discrete choices are made from them by inverse-CDF lookups
(`categorical`), which need no generator of their own.

`SampleStreams.for_tokens(seed, tokens)` derives each sample's seed from (run seed, sample token) and
nothing else - a counterfactual variant of a sample, keyed by the same token, sees the same stream as the
factual scene, so what differs between them comes from the edit, not from sampling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from xhgp.seeds import derived_seed


def sample_seed(run_seed: int, key: str) -> int:
    """A 63-bit seed from (run seed, sample key), the same on every machine and in every process."""
    return derived_seed(int(run_seed), key)


@dataclass(frozen=True)
class SampleStreams:
    """Per-sample generators of one batch, in the batch's graph order (CPU generators)."""

    generators: tuple[torch.Generator, ...]

    @classmethod
    def for_tokens(cls, run_seed: int, tokens: Sequence[str]) -> SampleStreams:
        """Streams seeded by (run seed, token): what inference, evaluation and the runner use."""
        return cls(tuple(torch.Generator().manual_seed(sample_seed(run_seed, t)) for t in tokens))

    @classmethod
    def spawn(cls, generator: torch.Generator, count: int) -> SampleStreams:
        """`count` streams seeded from one generator (training: the batch's draws follow the epoch's)."""
        seeds = torch.randint(0, 2**62, (count,), generator=generator)
        return cls(tuple(torch.Generator().manual_seed(int(s)) for s in seeds))

    @classmethod
    def paired(cls, generator: torch.Generator, pairs: int) -> SampleStreams:
        """2 x `pairs` streams for P factual graphs then their P counterfactuals, counterfactual i seeded as
        factual i (training's common random numbers: a pair's difference comes from the edit, as at
        inference, where both are keyed by the factual's token)."""
        seeds = torch.randint(0, 2**62, (pairs,), generator=generator).repeat(2)
        return cls(tuple(torch.Generator().manual_seed(int(s)) for s in seeds))

    def __len__(self) -> int:
        return len(self.generators)

    def uniform(self, *shape: int) -> torch.Tensor:
        """[B, *shape] float32 in [0, 1): row b from sample b's generator."""
        if not self.generators:
            return torch.zeros(0, *shape)
        return torch.stack([torch.rand(shape, generator=g) for g in self.generators])

    def normal(self, *shape: int) -> torch.Tensor:
        """[B, *shape] float32 standard normal: row b from sample b's generator."""
        if not self.generators:
            return torch.zeros(0, *shape)
        return torch.stack([torch.randn(shape, generator=g) for g in self.generators])


def last_positive(weights: torch.Tensor) -> torch.Tensor:
    """[M] the index of each row's last positive weight (the last index for a row without one). weights:
    [M, D]."""
    return weights.shape[1] - 1 - torch.argmax((weights.flip(1) > 0).to(torch.int8), dim=1)


def categorical(
    weights: torch.Tensor, u: torch.Tensor, last: torch.Tensor | int | None = None
) -> torch.Tensor:
    """Index drawn from each row of non-negative `weights` [M, D] with uniforms `u` [M] in [0, 1).

    Option j is chosen when u * total falls in [cdf_{j-1}, cdf_j), so zero-weight options are never chosen
    and the draw depends on the row's own weights and uniform only (no batch-wide state). `last`: each
    row's `last_positive` option ([M], or one int for all rows), when the caller already knows it (the
    sampler's option table, k-means' positive weights): the same draw without searching for it."""
    cdf = torch.cumsum(weights, dim=1)
    target = (u * cdf[:, -1]).unsqueeze(1)
    choice = torch.searchsorted(cdf, target, right=True).squeeze(1)
    if last is None:
        last = last_positive(weights)
    if isinstance(last, int):
        return choice.clamp_max_(last)
    return torch.minimum(choice, last)
