"""One seed derivation: stable across processes and machines, sensitive to every part, typed parts only."""

from __future__ import annotations

import subprocess
import sys

import pytest

from xhgp.model.streams import sample_seed
from xhgp.seeds import derived_seed


def test_the_model_streams_keep_their_seeds():
    # the value every shipped golden and MODEL.md figure was computed with
    assert sample_seed(0, "abc") == derived_seed(0, "abc")
    assert derived_seed(0, "abc") == 1850370279456314624


def test_every_part_counts_and_the_range_is_63_bits():
    seeds = {derived_seed("edit", 0, "v0", "tok", i) for i in range(100)}
    assert len(seeds) == 100
    assert derived_seed("edit", 1, "v0", "tok", 0) != derived_seed("edit", 0, "v0", "tok", 0)
    assert derived_seed("a", "b") != derived_seed("ab")
    assert all(0 <= s < 2**63 for s in seeds)


def test_the_same_in_another_process():
    code = "from xhgp.seeds import derived_seed; print(derived_seed('sweep', 3, 'distance'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert int(out) == derived_seed("sweep", 3, "distance")


@pytest.mark.parametrize("part", [1.0, True, None, b"x"])
def test_parts_are_ints_and_strings(part):
    with pytest.raises(TypeError, match="ints and strings"):
        derived_seed("x", part)
