"""Re-simulation started before the model loads: `xhgp cf run` replays each scenario file's recording up to
its sample while torch, the checkpoint and the predictors load, instead of after them.

The replay from the recording's start is most of a re-simulation (1.6 s of 1.7 s for one demo sample), and
it depends only on the file's sample, which the start-up index gives without torch or the devkit. A file
that will not compile, or names no world edit (only those are re-simulated), starts nothing here: the run
itself reports its errors and plans its ground truth as before.
"""

from __future__ import annotations

from pathlib import Path

from dsl.compiler import SceneProvider, bind
from dsl.compose import load_document
from dsl.sweeps import expand
from xhgp.errors import UserError
from xhgp.problems import ScenarioError
from xhgp.resim.resimulate import Resimulator, timestamp_step
from xhgp.synth.resim_bundle import ResimBundle, open_bundle

RESIMULATED_OPS = frozenset({"insert_agent", "remove_agents"})  # runner.ground_truth.plan simulates these


def _needs_resimulation(data: dict) -> bool:
    edits = data.get("edits") or []
    return isinstance(edits, list) and any(
        isinstance(e, dict) and e.get("op") in RESIMULATED_OPS for e in edits
    )


def _replay_plan(files: list[Path], provider: SceneProvider) -> dict[str, tuple[ResimBundle, int]]:
    """{dataroot: (its bundle, the earliest simulation step among the variants with world edits of the first
    file that re-simulates on that dataroot)} (files run in order and a replay only goes forward)."""
    plan: dict[str, tuple[ResimBundle, int]] = {}
    bundles: dict[str, ResimBundle | None] = {}
    for path in files:
        try:
            variants = expand(load_document(path))
        except (ScenarioError, UserError, OSError):
            continue
        this_file: dict[str, tuple[ResimBundle, int]] = {}
        for v in variants:
            if not _needs_resimulation(v.source.data):
                continue
            try:
                scene, dataset = bind(v.source, provider)
                root = dataset.dataroot
                if root not in bundles:
                    bundles[root] = open_bundle(root)
                if root in plan or bundles[root] is None:
                    continue
                step = timestamp_step(dataset.sample_timestamp(scene.sample_token))
            except (ScenarioError, UserError):
                continue
            earlier = this_file.get(root, (None, step))[1]
            this_file[root] = (bundles[root], min(step, earlier))
        plan.update(this_file)
    return plan


def first_replay_steps(files: list[Path], provider: SceneProvider) -> dict[str, int]:
    """{dataroot: the step its replay is warmed to} (see `_replay_plan`)."""
    return {root: step for root, (_, step) in _replay_plan(files, provider).items()}


def warm_resimulators(files: list[Path], provider: SceneProvider) -> dict[str, Resimulator]:
    """{dataroot: a Resimulator whose worker is already replaying towards the first step it will need}, for
    `Runner(resimulators=...)`; empty when no file re-simulates."""
    warm = {}
    for root, (bundle, step) in _replay_plan(files, provider).items():
        warm[root] = Resimulator(bundle)
        warm[root].warm(step)
    return warm
