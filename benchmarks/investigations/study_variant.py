"""Not a question: one variant of a study file compiled on each selected sample where it applies, shared by
the scripts that measure one edit (`in_the_way_share.py`, `walker_beyond_the_leader.py`)."""

from __future__ import annotations

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.problems import ScenarioError


def compiled_variant(study: str, name: str):
    """(the study's spec, its dataset, the variant's id, the variant compiled on every selected sample it
    compiles on) for the
    study's first variant whose scenario is `name`; a sample where the edit is not meaningful (no crosswalk
    ahead, no leader to remove) is left out. Exits with the study's variants when it has no such one."""
    spec = load_study(study)
    provider = SceneProvider()
    dataset = provider.dataset(spec.dataroot, spec.version)
    chosen = [(vid, v) for vid, v in spec.variants if vid.split("/")[0] == name]
    if not chosen:
        raise SystemExit(f"{study} has no variant {name!r}: {', '.join(v for v, _ in spec.variants)}")
    vid, variant = chosen[0]
    compiled = []
    for token in select_samples(spec, provider):
        try:
            compiled.append(compile_on(variant, dataset.scene(token), dataset))
        except ScenarioError:
            continue
    return spec, dataset, vid, compiled
