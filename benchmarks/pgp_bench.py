"""XHGP against the reference PGP code (issue 21, section 4), side by side in one process, on the same demo
samples, both with untrained weights of their published configurations (no PGP checkpoint is public), and
the shipped XHGP checkpoint as a third row.

    git clone https://github.com/nachiket92/PGP /tmp/PGP     # the reference code (MIT), not part of this repo
    pip install positional-encodings==4.0.0                  # its one extra dependency (the API it imports)
    python benchmarks/pgp_bench.py --pgp /tmp/PGP [--repeats 5]

Each demo Scene is turned into PGP's inputs as its graph dataset builds them (`datasets/nuScenes/
nuScenes_graphs.py`): lane nodes of up to 20 poses with (x, y, yaw, stop line, crosswalk, no-successor
flag), agent histories (x, y, v, a, yaw rate), the successor / proximal look-up table with its goal edge,
agent-node masks at 10 m and the initial-node distribution; padded, as PGP pads, to the largest counts over
the benchmarked samples. PGP's inputs are stacked before the clock starts (its DataLoader's collation is not
timed); XHGP's graphs are built beforehand too, while its collation and the typed Predictions are timed
(`predict_samples` with prebuilt graphs). Both sample 1000 traversals and cluster them into 10 modes
(PGP: scikit-learn's KMeans per sample through Ray, as its `cluster_traj` does; XHGP: the batched k-means).

Figures: the median per-sample latency at batch 1 on one thread over 30 samples, and the samples/s at batch
32 on two threads (the median of --repeats runs, with the slowest), ratios PGP / XHGP in the same run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from nuscenes.eval.prediction.splits import get_prediction_challenge_split

from xhgp.allocator import keep_freed_memory
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import Scene
from xhgp.graph import build_heterograph
from xhgp.inference import InferenceInput, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.model.xhgp import XHGP

AGENT_NODE_RADIUS_M = 10.0  # PGP's get_agent_node_masks
HORIZON = 15


def _padded(rows: list[np.ndarray], count: int, length: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """PGP's list_to_tensor: features [count, length, width] (zeros where missing) and masks (ones there)."""
    feats, masks = np.zeros((count, length, width)), np.ones((count, length, width))
    for i, r in enumerate(rows):
        feats[i, : len(r)] = r
        masks[i, : len(r)] = 0
    return feats, masks


def pgp_inputs(scene: Scene, sizes: dict[str, int]) -> dict:
    """One Scene as one sample of PGP's graph dataset (numpy, unbatched)."""
    lanes = []
    for node in scene.lanes:
        flags = node.flags[:, [0, 2]].astype(float)  # stop line, pedestrian crossing
        boundary = np.full((len(node.poses), 1), float(not node.successors))
        lanes.append(np.concatenate([node.poses, flags, boundary], 1))
    lane_feats, lane_masks = _padded(lanes, sizes["nodes"], 20, 6)
    s_next = np.zeros((sizes["nodes"], sizes["neighbours"] + 1))
    edge_type = np.zeros_like(s_next, dtype=int)
    for i, node in enumerate(scene.lanes):
        for j, (dst, kind) in enumerate([(d, 1) for d in node.successors] + [(d, 2) for d in node.proximal]):
            s_next[i, j], edge_type[i, j] = dst, kind
        s_next[i, -1], edge_type[i, -1] = i + sizes["nodes"], 3
    out = {
        "map": {
            "lane_node_feats": lane_feats,
            "lane_node_masks": lane_masks,
            "s_next": s_next,
            "edge_type": edge_type,
        }
    }
    agent_masks = {}
    for kind, mask_key, agents in (
        ("vehicles", "vehicle_masks", scene.vehicles()),
        ("pedestrians", "pedestrian_masks", scene.pedestrians()),
    ):
        histories = [a.history[a.history_mask] for a in agents]
        out[kind], out[mask_key] = _padded(histories, sizes[kind], 5, 5)
        near = np.ones((sizes["nodes"], sizes[kind]))
        for i, node in enumerate(scene.lanes):
            for j, a in enumerate(agents):
                if np.linalg.norm(node.poses[:, :2] - a.position, axis=1).min() <= AGENT_NODE_RADIUS_M:
                    near[i, j] = 0
        agent_masks[kind] = near
    out["agent_node_masks"] = agent_masks
    init = np.zeros(sizes["nodes"])
    starts = list(scene.traversal.initial_nodes) or [0]
    init[starts] = 1 / len(starts)
    out["init_node"] = init
    out["target"] = scene.focal.history
    return out


def pgp_batch(samples: list[dict]) -> dict:
    """Stacked float tensors in the layout of PGP's `PredictionModel.forward`."""

    def stack(get) -> torch.Tensor:
        return torch.as_tensor(np.stack([get(s) for s in samples]), dtype=torch.float32)

    return {
        "target_agent_representation": stack(lambda s: s["target"]),
        "map_representation": {k: stack(lambda s, k=k: s["map"][k]) for k in samples[0]["map"]},
        "surrounding_agent_representation": {
            k: stack(lambda s, k=k: s[k])
            for k in ("vehicles", "vehicle_masks", "pedestrians", "pedestrian_masks")
        },
        "agent_node_masks": {
            k: stack(lambda s, k=k: s["agent_node_masks"][k]) for k in ("vehicles", "pedestrians")
        },
        "init_node": stack(lambda s: s["init_node"]),
        "node_seq_gt": torch.zeros(len(samples), HORIZON),
    }


def pgp_model(checkout: Path) -> torch.nn.Module:
    """PGP's model of `configs/pgp_gatx2_lvm_traversal.yml`, untrained (its importing starts Ray)."""
    sys.path.insert(0, str(checkout))
    from models.aggregators.pgp import PGP
    from models.decoders.lvm import LVM
    from models.encoders.pgp_encoder import PGPEncoder
    from models.model import PredictionModel

    cfg = yaml.safe_load((checkout / "configs" / "pgp_gatx2_lvm_traversal.yml").read_text())
    model = PredictionModel(
        PGPEncoder(cfg["encoder_args"]), PGP(cfg["aggregator_args"]), LVM(cfg["decoder_args"])
    )
    return model.eval()


def _sizes(scenes: list[Scene]) -> dict[str, int]:
    return {
        "nodes": max(len(s.lanes) for s in scenes),
        "neighbours": max(len(n.successors) + len(n.proximal) for s in scenes for n in s.lanes),
        "vehicles": max(max(len(s.vehicles()) for s in scenes), 1),
        "pedestrians": max(max(len(s.pedestrians()) for s in scenes), 1),
    }


def _timed(run, repeats: int) -> tuple[float, float]:
    """(median, slowest) seconds of `repeats` calls after one warm-up call."""
    run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), max(times)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--pgp", type=Path, required=True, help="a checkout of github.com/nachiket92/PGP")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    keep_freed_memory(os.environ)  # as the command line runs (GLIBC_TUNABLES= keeps glibc's defaults)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][:64]
    scenes = [extractor.scene(t) for t in tokens]
    graphs = [build_heterograph(s) for s in scenes]
    sizes = _sizes(scenes)
    print(f"{len(scenes)} demo samples; PGP padding: {sizes}")
    pgp_samples = [pgp_inputs(s, sizes) for s in scenes]
    torch.manual_seed(0)
    pgp = pgp_model(args.pgp.resolve())
    shipped, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    torch.manual_seed(0)
    untrained = XHGP(shipped.config).eval()
    singles = [pgp_batch([p]) for p in pgp_samples[:31]]
    batch32 = pgp_batch(pgp_samples[:32])
    inputs = [InferenceInput(s, g) for s, g in zip(scenes, graphs, strict=True)]
    with torch.no_grad():
        out = pgp(batch32)
    traj, probs = out["traj"], out["probs"]
    if not (torch.isfinite(traj).all() and torch.isfinite(probs).all()):
        raise SystemExit("PGP's output is not finite on these inputs: the conversion is wrong")
    print(f"PGP output: traj {list(traj.shape)}, probs {list(probs.shape)}, finite")

    def xhgp_runs(model: XHGP) -> tuple[list, object]:
        return (
            [lambda i=i: predict_samples(model, [inputs[i]], seed=i, batch_size=1) for i in range(31)],
            lambda: predict_samples(model, inputs[:32], seed=0, batch_size=32),
        )

    with torch.no_grad():
        runs = {
            "PGP, untrained": ([lambda b=b: pgp(b) for b in singles], lambda: pgp(batch32)),
            "XHGP, untrained": xhgp_runs(untrained),
            f"XHGP, {SHIPPED_CHECKPOINT.stem}": xhgp_runs(shipped),
        }
        latency, throughput = {}, {}
        torch.set_num_threads(1)
        for name, (one_by_one, _) in runs.items():
            one_by_one[0]()
            times = []
            for run in one_by_one[1:]:
                t0 = time.perf_counter()
                run()
                times.append(time.perf_counter() - t0)
            latency[name] = statistics.median(times)
        torch.set_num_threads(2)
        for name, (_, whole) in runs.items():
            throughput[name] = _timed(whole, args.repeats)
    reference = latency["PGP, untrained"], throughput["PGP, untrained"][0]
    print(
        "| model | batch 1, 1 thread (ms/sample) | PGP / it | batch 32, 2 threads (samples/s, slowest) | it / PGP |"
    )
    print("|---|---|---|---|---|")
    for name in runs:
        median, slowest = throughput[name]
        print(
            f"| {name} | {latency[name] * 1000:.1f} | {reference[0] / latency[name]:.2f}x | "
            f"{32 / median:.1f} ({32 / slowest:.1f}) | {reference[1] / median:.2f}x |"
        )


if __name__ == "__main__":
    main()
