"""Not a question: one variant of a study file compiled on each selected sample where it applies, and the
command line that names it with a checkpoint, shared by the scripts that measure one edit
(`in_the_way_share.py`, `walker_beyond_the_leader.py`, `leader_motion_in_simulation.py`,
`no_effect_changes.py`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.errors import UserError
from xhgp.inference.predictor import Predictor
from xhgp.inference.predictor_spec import load_predictor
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


def variant_parser(doc: str, checkpoint_help: str, variant: str) -> argparse.ArgumentParser:
    """A script's command line: --checkpoint (required), --study (default faithfulness-demo), --variant
    (the study's scenario name, default `variant`); `doc`'s first paragraph is its description."""
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True, help=checkpoint_help)
    parser.add_argument("--study", default="scenarios/studies/faithfulness-demo.yaml")
    parser.add_argument("--variant", default=variant, help="the study's scenario name")
    return parser


def variant_and_predictor(parser: argparse.ArgumentParser, args: argparse.Namespace):
    """`compiled_variant` of args.study / args.variant and the predictor of args.checkpoint (a file, a shipped
    name or a predictor spec such as physics:cv); a checkpoint that cannot be loaded is one usage error."""
    spec, dataset, vid, compiled = compiled_variant(args.study, args.variant)
    name = args.checkpoint if ":" in args.checkpoint else str(Path(args.checkpoint))
    try:
        predictor: Predictor = load_predictor(name, spec.samples_per_prediction)
    except UserError as exc:
        parser.error(str(exc))
    return spec, dataset, vid, compiled, predictor
