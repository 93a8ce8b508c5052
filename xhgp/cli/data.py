"""Data commands: `synth`, `demo`, `extract`, `show`."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.cli.common import (
    add_data_args,
    add_out_arg,
    add_quiet_arg,
    add_token_arg,
    check_token,
    non_negative_int,
    positive_int,
)
from xhgp.errors import UserError

if TYPE_CHECKING:
    from xhgp.data.provider import SceneProvider
    from xhgp.resim.resimulate import Resimulator
    from xhgp.synth.layout import LayoutOptions


def register(sub: argparse._SubParsersAction) -> None:
    for add in (_add_synth, _add_demo, _add_extract, _add_show):
        add(sub)


def _add_synth(sub: argparse._SubParsersAction) -> None:
    """`xhgp synth`."""
    p = sub.add_parser(
        "synth",
        help="simulate the synthetic town with SUMO and write it as a nuScenes-format dataroot",
        description="Build the town's road network, simulate cars, trucks, buses, bicycles, motorcycles and pedestrians "
        "at 0.5 s with SUMO, cut 20 s scenes that follow an ego car, and write the 13 nuScenes v1.0 tables, the map "
        "expansion 1.3 files and maps/prediction/prediction_scenes.json, and in xhgp-resim/ what re-simulating a "
        "sample needs (the SUMO inputs, seed and instance ids; docs/resimulation.md). The same seed gives "
        "byte-identical files. "
        "Needs the synth extra (pip install 'xhgp[synth]').",
    )
    p.add_argument("--out", required=True, type=Path, help="output dataroot (must not exist, or be empty)")
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        help="random seed of the traffic (default 0; with --demo, 7: the shipped demo's seed)",
    )
    p.add_argument(
        "--version", default="v1.0-trainval", help="name of the table directory (default v1.0-trainval)"
    )
    from xhgp.synth.defaults import DEFAULT_SCENES

    for split, n in DEFAULT_SCENES.items():
        p.add_argument(
            f"--{split.replace('_', '-')}-scenes",
            type=non_negative_int,
            default=n,
            dest=f"scenes_{split}",
            metavar="N",
            help=f"scenes in the {split} split (default {n})",
        )
    _add_layout_args(p)
    p.add_argument(
        "--demo",
        action="store_true",
        help="build the demo set instead: 10 mini scenes chosen to hold the paper's situations",
    )
    p.add_argument(
        "--archive",
        type=Path,
        default=None,
        help="also pack the dataroot into this reproducible .tar.xz (how the shipped demo is made)",
    )
    add_quiet_arg(p)
    p.set_defaults(func=cmd_synth)


def _add_demo(sub: argparse._SubParsersAction) -> None:
    """`xhgp demo`."""
    p = sub.add_parser(
        "demo",
        help="the main job: summarise the dataset, draw a scene, and run the paper's counterfactual scenarios",
        description="Load the dataset through nuscenes-devkit, draw one prediction sample, summarise the tables, splits "
        "and map layers into OUT/summary.md and OUT/summary.json, and run the shipped paper scenarios "
        "(scenarios/paper) with the shipped checkpoint into OUT/scenarios (reports and figures).",
    )
    add_data_args(p)
    add_out_arg(p, Path("outputs/demo"), "output directory")
    add_token_arg(p, "one in a roundabout, else the first")
    p.add_argument(
        "--scenarios",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also run the shipped paper scenarios (default: yes)",
    )
    p.set_defaults(func=cmd_demo)


def _add_extract(sub: argparse._SubParsersAction) -> None:
    """`xhgp extract`."""
    p = sub.add_parser(
        "extract",
        help="extract a split's prediction samples into the Scene cache (parallel, resumable)",
        description="Extract every prediction token of a split into typed Scenes (focal agent, agents, lane graph, "
        "ground-truth traversal) through nuscenes-devkit, and pack their heterographs for training. The cache is "
        "keyed by the dataset, split, settings and code version; an interrupted run resumes; corrupt entries are "
        "reported and extracted again.",
    )
    add_data_args(p)
    p.add_argument("--split", required=True, help="mini_train, mini_val, train, train_val or val")
    add_out_arg(p, None, "cache directory (default: ~/.cache/xhgp/scenes or $XHGP_CACHE)")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=os.cpu_count() or 1,
        help="parallel processes (default: all cores)",
    )
    p.add_argument(
        "--limit", type=positive_int, default=None, help="only the split's first N tokens (a quick look)"
    )
    add_quiet_arg(p)
    p.set_defaults(func=cmd_extract)


def _add_show(sub: argparse._SubParsersAction) -> None:
    """`xhgp show`."""
    p = sub.add_parser(
        "show",
        help="draw one prediction sample as its Scene: lane nodes, agents, history, future, graph edges",
        description="Draw a Scene in the focal agent's frame (+y ahead): lane nodes with direction arrows, their ids "
        "(as drop_lanes takes them) and stop-line / crosswalk / traffic-light flags, agents as oriented boxes "
        "coloured by type, 2 s histories dashed, the recorded future, and with --edges the heterograph's edges.",
    )
    add_data_args(p)
    add_token_arg(p)
    p.add_argument(
        "--edges", action=argparse.BooleanOptionalAction, default=False, help="draw the heterograph's edges"
    )
    add_out_arg(p, Path("outputs/show/scene.png"), "PNG to write")
    p.set_defaults(func=cmd_show)


def _add_layout_args(p: argparse.ArgumentParser) -> None:
    from xhgp.synth.layout import LAYOUTS

    g = p.add_argument_group(
        "street layout",
        "A grid of junctions with an avenue and a roundabout (xhgp/synth/layout.py). --layout picks a preset; "
        "the other options change it. Every shipped dataroot is the 'town' layout.",
    )
    g.add_argument(
        "--layout",
        default="town",
        choices=sorted(LAYOUTS),
        help="preset: town (the shipped 4x3 town), heldout (5x4, 30 km/h streets; kept out of training), "
        "grid-3x4 (no roundabout, three-lane avenue)",
    )
    g.add_argument(
        "--grid", default=None, metavar="COLSxROWS", help="junctions west-east x north-south, e.g. 5x4"
    )
    g.add_argument(
        "--block-m", type=float, default=None, metavar="M", help="metres between junctions (60-300)"
    )
    g.add_argument(
        "--avenue-row",
        default=None,
        metavar="ROW|none",
        help="which row (0 = northern) is the avenue, or none",
    )
    g.add_argument(
        "--avenue-lanes", type=int, default=None, metavar="N", help="avenue lanes per direction (1-3)"
    )
    g.add_argument(
        "--street-lanes", type=int, default=None, metavar="N", help="street lanes per direction (1-3)"
    )
    g.add_argument(
        "--roundabout",
        default=None,
        action=argparse.BooleanOptionalAction,
        help="a roundabout at the avenue's east end",
    )
    for road in ("avenue", "street", "ring"):
        g.add_argument(
            f"--{road}-speed-kmh",
            type=float,
            default=None,
            metavar="KMH",
            help=f"speed limit of the {road} roads (up to 50 km/h)",
        )
    g.add_argument(
        "--four-way-controls",
        default=None,
        metavar="C,C",
        help="controls drawn for four-way junctions: traffic_light, allway_stop, priority, right_before_left",
    )
    g.add_argument("--t-controls", default=None, metavar="C,C", help="controls drawn for T-junctions")
    g.add_argument(
        "--control-seed",
        type=non_negative_int,
        default=None,
        metavar="N",
        help="seed of the drawn junction controls",
    )


def layout_options(args: argparse.Namespace) -> LayoutOptions:
    """The preset of --layout with the command line's changes (a LayoutOptions; UserError if impossible)."""
    from dataclasses import replace

    from xhgp.synth.layout import named_layout

    changes: dict = {}
    if args.grid is not None:
        cols, sep, rows = args.grid.lower().partition("x")
        if not sep or not cols.isdigit() or not rows.isdigit():
            raise UserError(f"--grid {args.grid!r}: expected COLSxROWS, e.g. 5x4")
        changes |= {"columns": int(cols), "rows": int(rows)}
    if args.avenue_row is not None:
        if args.avenue_row != "none" and not args.avenue_row.isdigit():
            raise UserError(f"--avenue-row {args.avenue_row!r}: expected a row number or none")
        changes["avenue_row"] = None if args.avenue_row == "none" else int(args.avenue_row)
    for key in ("block_m", "avenue_lanes", "street_lanes", "roundabout", "control_seed"):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    for road in ("avenue", "street", "ring"):
        kmh = getattr(args, f"{road}_speed_kmh")
        if kmh is not None:
            changes[f"{road}_speed"] = round(kmh / 3.6, 2)
    for key in ("four_way_controls", "t_controls"):
        if getattr(args, key) is not None:
            changes[key] = tuple(c.strip() for c in getattr(args, key).split(",") if c.strip())
    options = named_layout(args.layout)
    if changes:
        options = replace(options, name=f"{args.layout}+custom", **changes)
    options.check()
    return options


def cmd_synth(args: argparse.Namespace) -> int:
    from xhgp.synth.pipeline import SynthSettings, synthesize

    layout = layout_options(args)
    if args.demo and layout.name != "town":
        raise UserError("--demo builds the shipped demo, which is the 'town' layout: drop the layout options")
    if args.demo:
        from xhgp.synth.demo_builder import build_demo

        situations = build_demo(args.out, seed=7 if args.seed is None else args.seed, progress=not args.quiet)
        result = {"dataroot": str(args.out), "situations": situations}
    else:
        scenes = {k[len("scenes_") :]: v for k, v in vars(args).items() if k.startswith("scenes_")}
        settings = SynthSettings(seed=args.seed or 0, scenes=scenes, version=args.version, layout=layout)
        result = synthesize(args.out, settings, progress=not args.quiet)
    if args.archive:
        from xhgp.synth.demo_builder import pack

        pack(args.out, args.archive)
        result["archive"] = str(args.archive)
    print(json.dumps(result, indent=2))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from runner.resim_warmup import warm_resimulators
    from runner.shipped import shipped_scenarios
    from xhgp.data.provider import SceneProvider

    scenarios = args.scenarios and args.dataroot is None
    files = shipped_scenarios("paper") if scenarios else []
    provider = SceneProvider()
    warm = warm_resimulators(files, provider)  # SUMO replays while the dataset is summarised and drawn
    try:
        return _demo(args, files, provider, warm)
    finally:
        for resim in warm.values():
            resim.close()


def _demo(
    args: argparse.Namespace, files: list[Path], provider: SceneProvider, warm: dict[str, Resimulator]
) -> int:
    from xhgp.data.dataset import map_name_of_sample, open_nuscenes
    from xhgp.data.summary import summarize_dataset, summary_markdown
    from xhgp.viz.sample_view import render_sample
    from xhgp.viz.scene_picker import pick_token

    nusc = open_nuscenes(args.dataroot, args.version)
    summary = summarize_dataset(nusc)
    token = args.token or pick_token(nusc)
    instance, sample = check_token(nusc, token)
    args.out.mkdir(parents=True, exist_ok=True)
    from nuscenes.map_expansion.map_api import NuScenesMap

    location = map_name_of_sample(nusc, sample)
    picture = render_sample(
        nusc,
        NuScenesMap(nusc.dataroot, location),
        sample,
        args.out / "scene.png",
        focal_instance=instance,
        title=f"{token[:8]}…_{sample[:8]}… ({location})",
    )
    summary["picture"] = {"token": token, "path": str(picture)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    (args.out / "summary.md").write_text(summary_markdown(summary))
    print(summary_markdown(summary))
    print(f"wrote {picture}, {args.out / 'summary.md'} and {args.out / 'summary.json'}")
    if files:
        from runner.single.run import Runner
        from runner.single.run_files import run_files

        print(f"\nrunning the {len(files)} shipped paper scenarios with the shipped checkpoint:")
        runner = Runner.from_checkpoint(provider=provider, resimulators=warm)
        try:
            run_files(files, out=args.out / "scenarios", runner=runner, quiet=True)
        finally:
            runner.close()
    return 0


def cmd_extract(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.packed_graphs import extract_and_pack

    nusc = open_nuscenes(args.dataroot, args.version)
    result = extract_and_pack(
        nusc, args.split, args.out, workers=max(1, args.workers), progress=not args.quiet, limit=args.limit
    )
    rate = result.extracted / result.seconds if result.seconds > 0 else 0.0
    print(
        json.dumps(
            {
                "cache": str(result.directory),
                "tokens": result.tokens,
                "extracted": result.extracted,
                "reused": result.reused,
                "corrupt_reextracted": result.corrupt,
                "failed": len(result.failed),
                "seconds": round(result.seconds, 2),
                "samples_per_s": round(rate, 1),
            },
            indent=2,
        )
    )
    for token, why in sorted(result.failed.items())[:20]:
        print(f"failed {token}: {why}", file=sys.stderr)
    if result.failed:
        raise UserError(
            f"{len(result.failed)} of {result.tokens} samples could not be extracted (listed above)"
        )
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.graph import build_heterograph
    from xhgp.viz.scene_picker import pick_token
    from xhgp.viz.scene_view import render_scene

    nusc = open_nuscenes(args.dataroot, args.version)
    scene = SceneExtractor(nusc).scene(args.token or pick_token(nusc))
    graph = build_heterograph(scene) if args.edges else None
    path = render_scene(scene, args.out, graph, label_ids=True)
    print(
        f"wrote {path}: {len(scene.lanes)} lane nodes, {len(scene.vehicles())} vehicles, "
        f"{len(scene.pedestrians())} pedestrians, traversal {list(scene.traversal.node_sequence)}"
    )
    return 0
