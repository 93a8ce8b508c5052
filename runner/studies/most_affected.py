"""A study's most affected (sample, variant) pairs as scenario files of their own (the variant's edits on
that sample), run with the study's predictor so the report links their `cf run` outputs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from runner.studies.study import StudyResult, most_affected
from xhgp.atomic_files import write_atomic

if TYPE_CHECKING:
    from runner.results import RunResult


def affected_scenarios(result: StudyResult, out: Path) -> list[Path]:
    """The most affected (sample, variant) pairs as scenario files (the variant's edits on that sample)."""
    spec = result.spec
    by_id = dict(spec.variants)
    paths = []
    directory = out / "most-affected"
    directory.mkdir(parents=True, exist_ok=True)
    for k, (sample, vid, change) in enumerate(most_affected(result, spec.figure_metric, spec.most_affected)):
        data = dict(by_id[vid].source.data)
        data.pop("extends", None)
        scene = {"token": sample}
        if spec.dataroot:
            scene["dataroot"] = spec.dataroot
        if spec.version:
            scene["version"] = spec.version
        doc = {
            "version": 1,
            "name": f"{spec.name}-{k + 1}",
            "description": f"{vid} on {sample}: {spec.figure_metric} changed by {change:+.3f}",
            "scene": scene,
            "model_seed": spec.model_seed,
            **{
                key: v
                for key, v in data.items()
                if key not in ("version", "name", "description", "scene", "model_seed", "expect")
            },
        }
        path = directory / f"{k + 1:02d}-{sample[:8]}.yaml"
        write_atomic(
            path,
            "# written by xhgp cf study: run it with xhgp cf run\n" + yaml.safe_dump(doc, sort_keys=False),
        )
        paths.append(path)
    return paths


@dataclass(frozen=True, eq=False)
class AffectedRun:
    """One of a study's most affected (sample, variant) pairs, run as a scenario file: `path` (written under
    `most-affected/`) and its `cf run` result."""

    path: Path
    run: RunResult


def run_most_affected(result: StudyResult, out: Path) -> tuple[AffectedRun, ...]:
    """Write the most affected pairs of `result` as scenario files under `out/most-affected/` and run each
    with the study's predictor (the report links their outputs; `write_study` writes them)."""
    from runner.single.run import Runner

    paths = affected_scenarios(result, out)
    if not paths:
        return ()
    runner = Runner.from_specs(
        [result.predictor_spec], result.spec.samples_per_prediction, seed=result.spec.model_seed
    )
    try:
        return tuple(AffectedRun(path, runner.run(path)) for path in paths)
    finally:
        runner.close()
