"""A summary of a nuScenes-format dataset: table sizes, categories, prediction splits and map layers."""

from __future__ import annotations

from collections import Counter

from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.map_expansion.map_api import NuScenesMap

from xhgp.constants import PREDICTION_SPLITS

MAP_LAYERS = (
    "lane",
    "lane_connector",
    "road_segment",
    "road_block",
    "ped_crossing",
    "walkway",
    "stop_line",
    "traffic_light",
    "drivable_area",
)


def summarize_dataset(nusc: NuScenes) -> dict:
    """Counts a researcher checks first: scenes, annotations per category, tokens per split, map records."""
    splits = {}
    for split in PREDICTION_SPLITS:
        try:
            splits[split] = len(get_prediction_challenge_split(split, dataroot=nusc.dataroot))
        except FileNotFoundError:
            splits[split] = 0
    maps = {}
    for location in sorted({log["location"] for log in nusc.log}):
        nusc_map = NuScenesMap(nusc.dataroot, location)
        maps[location] = {layer: len(getattr(nusc_map, layer)) for layer in MAP_LAYERS}
        maps[location]["stop_line_types"] = dict(
            sorted(Counter(s["stop_line_type"] for s in nusc_map.stop_line).items())
        )
    return {
        "version": nusc.version,
        "dataroot": str(nusc.dataroot),
        "scenes": len(nusc.scene),
        "samples": len(nusc.sample),
        "instances": len(nusc.instance),
        "annotations": len(nusc.sample_annotation),
        "annotations_per_category": dict(
            sorted(Counter(a["category_name"] for a in nusc.sample_annotation).items())
        ),
        "prediction_tokens": splits,
        "maps": maps,
        "scene_descriptions": {s["name"]: s["description"] for s in nusc.scene},
    }


def summary_markdown(summary: dict) -> str:
    lines = [
        f"# Dataset summary: {summary['version']}",
        "",
        f"dataroot: `{summary['dataroot']}`",
        "",
        f"- scenes: {summary['scenes']}, samples: {summary['samples']}, instances: {summary['instances']}, "
        f"annotations: {summary['annotations']}",
        "",
        "| category | annotations |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in summary["annotations_per_category"].items()],
        "",
        "| prediction split | tokens |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in summary["prediction_tokens"].items()],
        "",
    ]
    for name, layers in summary["maps"].items():
        lines += [f"## Map {name}", "", "| layer | records |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in layers.items() if k != "stop_line_types"]
        lines += [
            "",
            "stop lines by type: " + ", ".join(f"{k} {v}" for k, v in layers["stop_line_types"].items()),
            "",
        ]
    lines += ["## Scenes", "", "| scene | description |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in summary["scene_descriptions"].items()]
    return "\n".join(lines) + "\n"
