"""`xhgp train --config C`: min-ADE + behaviour cloning, AdamW, step learning rate, horizontal flips and,
when the config's `augment:` asks for them, perception errors (lane and agent dropout, history noise).

Every epoch writes `last.pt` (model, optimiser, scheduler, epoch, generator state: an interrupted run resumes
from it) and, when the validation minADE_5 improves, `best.pt`; `log.csv` / `log.json` hold the losses and
metrics per epoch, `curves.png` the learning curves and `machine.json` what each start ran on (the CPU and
its kernel path: two CPUs need not train alike). Data comes from the Scene cache (`xhgp extract`), extracted
first if needed.
"""

from __future__ import annotations

import csv
import os
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data.distributed import DistributedSampler
from tqdm import tqdm

from xhgp.constants import MEASURED_SPLITS
from xhgp.data.dataset import open_nuscenes
from xhgp.errors import UserError
from xhgp.finite_json import strict_dumps, with_reasons
from xhgp.inference.predict import forward_pass
from xhgp.metrics.displacement import displacement_metrics
from xhgp.metrics.measures import OLD_SPELLINGS
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint, save_checkpoint
from xhgp.model.config import DECODER_FIELDS, RULE_FIELDS
from xhgp.model.interaction import interaction_loss
from xhgp.model.leader_motion_loss import leader_motion_loss
from xhgp.model.off_lane import road_reference
from xhgp.model.paired_loss import paired_change_loss
from xhgp.model.stop_calibration import stop_loss, stop_weights
from xhgp.model.streams import SampleStreams
from xhgp.model.xhgp import XHGP, training_loss
from xhgp.packed_batches import PackedSource, PackedTrainingSet
from xhgp.packed_graphs import PackedSplit, extract_and_pack, load_split
from xhgp.training.augment import augment_perception, flip_horizontal
from xhgp.training.config import TrainConfig
from xhgp.training.machine import record_machine
from xhgp.training.paired import CounterfactualPairs, endless_pairs

if TYPE_CHECKING:
    from collections.abc import Iterator

    from nuscenes import NuScenes
    from torch.utils.data import DataLoader
    from torch_geometric.data import Batch


@dataclass(frozen=True)
class Ranks:
    """Where this process stands in a torchrun launch (world 1, rank 0 without one)."""

    rank: int = 0
    world: int = 1

    @classmethod
    def from_env(cls) -> Ranks:
        return cls(int(os.environ.get("RANK", "0")), int(os.environ.get("WORLD_SIZE", "1")))

    @property
    def main(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()


def _loader(
    nusc: NuScenes,
    split: str,
    limit: int | None,
    cfg: TrainConfig,
    train: bool,
    progress: bool,
    ranks: Ranks,
) -> DataLoader:
    """The batches of a split (for training, with the other towns' and the counterfactual samples: all with
    agent futures and a `counterfactual` flag when there are counterfactuals)."""
    if ranks.main:
        extract_and_pack(nusc, split, workers=cfg.workers, progress=progress, limit=limit)
    ranks.barrier()  # the other ranks read what rank 0 extracted
    data = load_split(nusc, split, limit=limit)
    if len(data) == 0:
        raise UserError(f"split {split} has no samples")
    factual = [data]
    if train and cfg.extra_dataroots:
        other_towns = [
            _extra_town_split(root, split, limit, cfg, progress, ranks) for root in cfg.extra_dataroots
        ]
        if progress:
            parts = [f"{len(d)} of {root}" for d, root in zip(other_towns, cfg.extra_dataroots, strict=True)]
            print(f"training on {len(data)} samples of {split} and {', '.join(parts)}")
        factual += other_towns
    counterfactual = []
    if train and cfg.counterfactual_data:
        counterfactual = [counterfactual_split(folder, nusc, cfg) for folder in cfg.counterfactual_data]
        if progress:
            print(
                f"training on {sum(len(d) for d in factual)} samples of {split} and "
                + ", ".join(f"{len(d)} counterfactual samples from {d.directory}" for d in counterfactual)
            )
    mixed = bool(counterfactual)  # factual and counterfactual samples batch with futures and a flag
    samples = PackedTrainingSet(
        [PackedSource(d, mixed, False if mixed else None) for d in factual]
        + [PackedSource(d, True, True) for d in counterfactual]
    )
    if train and ranks.world > 1:
        sampler = DistributedSampler(
            samples, num_replicas=ranks.world, rank=ranks.rank, shuffle=True, seed=cfg.seed
        )
        return samples.loader(cfg.batch_size, sampler=sampler)
    generator = torch.Generator().manual_seed(cfg.seed)
    return samples.loader(cfg.batch_size, shuffle=train, generator=generator)


def _extra_town_split(
    root: str, split: str, limit: int | None, cfg: TrainConfig, progress: bool, ranks: Ranks
) -> PackedSplit:
    """`split` of another town dataroot (extracted on rank 0 like the main one)."""
    other = open_nuscenes(root, cfg.version)
    if ranks.main:
        extract_and_pack(other, split, workers=cfg.workers, progress=progress, limit=limit)
    ranks.barrier()
    data = load_split(other, split, limit=limit)
    if len(data) == 0:
        raise UserError(f"extra_dataroots: {root} has no samples in its {split} split")
    return data


def counterfactual_split(folder: str, nusc: NuScenes, cfg: TrainConfig) -> PackedSplit:
    """A folder of `xhgp cf training-data`, checked to come from this dataroot and not from the split that
    chooses the best epoch."""
    data = PackedSplit(Path(folder))
    made_from = Path(data.meta.get("dataroot") or ".").resolve()
    if made_from != Path(nusc.dataroot).resolve():
        raise UserError(
            f"counterfactual_data {folder} was made from {made_from}, not the training dataroot "
            f"{Path(nusc.dataroot).resolve()}"
        )
    if data.meta.get("split") in (cfg.val_split, *MEASURED_SPLITS):
        raise UserError(
            f"counterfactual_data {folder} was made from the {data.meta.get('split')} split, which the "
            "lab measures on: make it from the training split"
        )
    return data


@torch.no_grad()
def validate(model: XHGP, loader: DataLoader, seed: int, samples: int | None = None) -> dict[str, float]:
    """Mean displacement metrics and BC loss over a loader; each sample's stream from (seed, its token)."""
    totals: dict[str, float] = {}
    n = 0
    for batch in loader:
        out = forward_pass(model, batch, [seed] * len(batch.token), batch.token, samples)
        _, parts = training_loss(out, batch)
        metrics = displacement_metrics(out.modes, out.probabilities, batch.y)
        b = out.modes.shape[0]
        for k, v in metrics.items():
            totals[k] = totals.get(k, 0.0) + float(v.sum())
        totals["bc_loss"] = totals.get("bc_loss", 0.0) + parts["bc"] * b
        n += b
    return {k: v / n for k, v in totals.items()}


def plot_curves(rows: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), dpi=100)
    epochs = [r["epoch"] for r in rows]
    axes[0].plot(epochs, [r["train_min_ade"] for r in rows], label="train minADE_10 (modes)")
    axes[0].plot(epochs, [r["val_minADE_5"] for r in rows], label="val minADE_5")
    axes[0].plot(epochs, [r["val_minADE_10"] for r in rows], label="val minADE_10")
    axes[0].set_ylabel("m")
    axes[1].plot(epochs, [r["train_bc"] for r in rows], label="train BC")
    axes[1].plot(epochs, [r["val_bc_loss"] for r in rows], label="val BC")
    if any(r.get("train_interaction") for r in rows):
        axes[1].plot(epochs, [r.get("train_interaction", 0.0) for r in rows], label="train interaction (m)")
    if any(r.get("train_off_lane") for r in rows):
        axes[1].plot(epochs, [r.get("train_off_lane", 0.0) for r in rows], label="train off-lane (m)")
    axes[2].plot(epochs, [r["val_MissRate_5"] for r in rows], label="val miss rate 5")
    axes[2].plot(epochs, [r["val_MissRate_10"] for r in rows], label="val miss rate 10")
    for ax in axes:
        ax.set_xlabel("epoch")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


@dataclass
class _RunState:
    """What a run carries from epoch to epoch (and a resume restores from last.pt)."""

    model: XHGP
    optimiser: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.StepLR
    generator: torch.Generator
    rows: list[dict]
    best: dict
    start_epoch: int


def train(cfg: TrainConfig, out_dir: Path, device: str = "cpu", progress: bool = True) -> dict:
    """Train (or resume) into `out_dir`; returns the best validation metrics.

    Under `torchrun --nproc_per_node N` it trains with DistributedDataParallel (gloo on CPU, nccl on CUDA):
    each rank sees 1/N of every epoch; rank 0 validates and writes checkpoints and logs.
    """
    if device != "cpu" and not torch.cuda.is_available():
        raise UserError(f"--device {device}: no CUDA device here; use --device cpu")
    _refuse_what_the_model_lacks(cfg)
    ranks = Ranks.from_env()
    if ranks.world > 1 and not dist.is_initialized():
        dist.init_process_group("gloo" if device == "cpu" else "nccl")
    progress = progress and ranks.main
    torch.manual_seed(cfg.seed)
    last = out_dir / "last.pt"
    start = None  # the weights a fine-tune starts from, read (and a wrong config refused) before extraction
    if cfg.init_checkpoint is not None and not last.is_file():
        start = _initial_weights(cfg)
    nusc = open_nuscenes(cfg.dataroot, cfg.version)
    train_loader = _loader(nusc, cfg.train_split, cfg.limit_train, cfg, True, progress, ranks)
    val_loader = _loader(nusc, cfg.val_split, cfg.limit_val, cfg, False, progress, ranks)
    pairs = _pairs(nusc, cfg, ranks, progress)
    state = _start_or_resume(cfg, last, ranks, progress, start)
    state.model.to(device)
    model = state.model
    _open_run_dir(out_dir, ranks)
    step_model = DistributedDataParallel(model, find_unused_parameters=True) if ranks.world > 1 else model

    for epoch in range(state.start_epoch, cfg.epochs):
        if isinstance(train_loader.sampler, DistributedSampler):
            train_loader.sampler.set_epoch(epoch)
        else:
            train_loader.generator.manual_seed(cfg.seed + epoch)  # the epoch's order: the same after a resume
        t0 = time.perf_counter()
        means, skipped = _train_epoch(cfg, step_model, state, train_loader, epoch, device, progress, pairs)
        state.scheduler.step()
        if not ranks.main:
            ranks.barrier()  # rank 0 validates and writes; the others wait for it
            continue
        val = validate(model, val_loader, cfg.seed)
        row = {
            "epoch": epoch + 1,
            "lr": state.optimiser.param_groups[0]["lr"],
            "seconds": time.perf_counter() - t0,
            "train_samples_per_s": len(train_loader.dataset) / (time.perf_counter() - t0),
            **{f"train_{k}": v for k, v in means.items()},
            "skipped_steps": skipped,
            **{f"val_{k}": v for k, v in val.items()},
        }
        state.rows.append(row)
        _save_epoch(cfg, state, out_dir, row, epoch)
        ranks.barrier()
        if progress:
            print(
                f"epoch {epoch + 1}: train minADE {row['train_min_ade']:.2f} BC {row['train_bc']:.2f} | "
                f"val minADE5 {val['minADE_5']:.2f} minADE10 {val['minADE_10']:.2f} MR10 {val['MissRate_10']:.2f}"
            )
    return state.best


# (checkpoint's decoder, the new one): the new one's parts that start afresh
FRESH_WHEN_GROWN = {
    ("latent", "yielding"): (
        "decoder.idm.",
        "decoder.leader_motion.",
        "decoder.leader_spread.",
        "decoder.leader_uncertainty.",
    )
}
# a model field that adds a head: the head's parameters, which start afresh when a fine-tune adds it
HEAD_OF_FIELD = {
    "stop_calibration": "stop_head.",
    "leader_sees_walkers": "decoder.walker_ahead.",
    "leader_sees_attribute": "decoder.leader_attribute.",
    "decoder_sees_leaders": "decoder.leader_context.",
    "decoder_sees_controls": "decoder.control_context.",
}


def _initial_weights(cfg: TrainConfig) -> dict[str, torch.Tensor]:
    """The state dict a fine-tune starts from: all of `cfg.init_checkpoint`'s, or (`init_decoder: false`)
    all but its decoder's, whose config may then differ from `cfg.model` in the decoder's fields only (and,
    either way, in the switches without weights, RULE_FIELDS). A decoder
    that grows the checkpoint's (the yielding decoder on the paper's) keeps its weights with
    `init_decoder: true`; only its new part starts afresh."""
    path = resolve_checkpoint(cfg.init_checkpoint)
    model, _ = load_checkpoint(path)
    grown = (model.config.decoder, cfg.model.decoder) in FRESH_WHEN_GROWN or any(
        getattr(cfg.model, field) and not getattr(model.config, field) for field in HEAD_OF_FIELD
    )
    rules = {name: getattr(model.config, name) for name in RULE_FIELDS}
    if cfg.init_decoder and not grown:
        return load_checkpoint(path, replace(cfg.model, **rules))[0].state_dict()
    decoder_of = {name: getattr(cfg.model, name) for name in DECODER_FIELDS + RULE_FIELDS}
    if replace(model.config, **decoder_of) != cfg.model:
        checkpoint_decoder = {name: getattr(model.config, name) for name in DECODER_FIELDS}
        load_checkpoint(path, replace(cfg.model, **checkpoint_decoder, **rules))  # names the difference
    if cfg.init_decoder:
        return model.state_dict()
    return {k: v for k, v in model.state_dict().items() if not k.startswith("decoder.")}


def _load_start(model: XHGP, start: dict[str, torch.Tensor], cfg: TrainConfig) -> None:
    """Load a fine-tune's starting weights; only the parts meant to start afresh may be missing."""
    missing, unexpected = model.load_state_dict(start, strict=False)
    fresh = (
        ("decoder.",) if not cfg.init_decoder else tuple(p for ps in FRESH_WHEN_GROWN.values() for p in ps)
    ) + tuple(HEAD_OF_FIELD.values())
    wrong = [k for k in missing if not k.startswith(fresh)] + list(unexpected)
    if wrong:
        raise UserError(f"{cfg.init_checkpoint}: its weights do not fit the model ({', '.join(wrong[:5])})")


def _start_or_resume(
    cfg: TrainConfig, last: Path, ranks: Ranks, progress: bool, start: XHGP | None = None
) -> _RunState:
    """A new run's model (from `start`'s weights, `cfg.init_checkpoint`, when given), optimiser, scheduler and
    generator, or those of `last` when it exists."""
    model = XHGP(cfg.model)  # built on a resume too: the global random state moves as in a fresh run
    generator = torch.Generator().manual_seed(cfg.seed + 1000 * ranks.rank)  # flips, traversals, z per rank
    if not last.is_file():
        if start is not None:
            _load_start(model, start, cfg)
            if progress:
                print(f"starting from the weights of {cfg.init_checkpoint}")
        optimiser = _optimiser(model, cfg)
        scheduler = torch.optim.lr_scheduler.StepLR(optimiser, cfg.lr_step_epochs, cfg.lr_gamma)
        return _RunState(model, optimiser, scheduler, generator, [], {BEST_BY: float("inf")}, 0)
    model, record = load_checkpoint(last, cfg.model)
    optimiser = _optimiser(model, cfg)
    optimiser.load_state_dict(record["optimiser"])
    scheduler = torch.optim.lr_scheduler.StepLR(optimiser, cfg.lr_step_epochs, cfg.lr_gamma)
    scheduler.load_state_dict(record["scheduler"])
    generator.set_state(record["generator"])
    if progress:
        print(f"resuming from {last} at epoch {record['epoch'] + 1}")
    return _RunState(
        model,
        optimiser,
        scheduler,
        generator,
        [current_log_row(r) for r in record["rows"]],
        current_log_row(record["best"]),
        record["epoch"] + 1,
    )


def _optimiser(model: XHGP, cfg: TrainConfig) -> torch.optim.AdamW:
    """AdamW with PyTorch's fused kernel on the CPU: one call for all the parameters instead of a loop over
    them (benchmarks/README.md); with `train_only`, over those parameters alone (the rest frozen)."""
    trained = _trained_parameters(model, cfg.train_only)
    fused = all(p.device.type == "cpu" for p in trained)
    return torch.optim.AdamW(trained, lr=cfg.lr, weight_decay=cfg.weight_decay, fused=fused or None)


def _refuse_what_the_model_lacks(cfg: TrainConfig) -> None:
    """A loss term or `train_only` prefix the model has nothing for, refused before any extraction."""
    if cfg.leader_motion_weight and cfg.model.leader_motion != "predicted":
        raise UserError(
            "leader_motion_weight needs model.leader_motion: predicted (a head to hold to the futures)"
        )
    if cfg.stop_weight and not cfg.model.stop_calibration:
        raise UserError("stop_weight needs model.stop_calibration: true (a stop head to train)")
    if cfg.leader_motion_counterfactual_weight != 1.0 and not (
        cfg.leader_motion_weight and cfg.counterfactual_data
    ):
        raise UserError(
            "leader_motion_counterfactual_weight weighs the counterfactual samples' leaders in the "
            "leader-motion term: it needs leader_motion_weight > 0 and counterfactual_data"
        )
    if cfg.model.fill_lane_gaps:
        raise UserError(
            "model.fill_lane_gaps is an inference rule (training's augmentation drops lanes from packed "
            "batches, where only the bridges apply): train with it off, then turn it on over the trained "
            "weights (benchmarks/investigations/rule_on_weights.py CK OUT fill_lane_gaps=true)"
        )
    if cfg.train_only:
        with torch.random.fork_rng():  # the run's model is built later from the same random state
            _trained_parameters(XHGP(cfg.model), cfg.train_only)


def _trained_parameters(model: XHGP, prefixes: tuple[str, ...]) -> list[torch.nn.Parameter]:
    """The parameters whose names start with one of `prefixes` (every one when there are none); the others
    stop taking gradients. A prefix that names no parameter is refused."""
    named = dict(model.named_parameters())
    unmatched = [p for p in prefixes if not any(name.startswith(p) for name in named)]
    if unmatched:
        parts = sorted({".".join(name.split(".")[:2]) for name in named})
        raise UserError(
            f"train_only: {', '.join(unmatched)} names no parameter of this model; its parts: {', '.join(parts)}"
        )
    trained = []
    for name, parameter in named.items():
        parameter.requires_grad_(not prefixes or name.startswith(prefixes))
        if parameter.requires_grad:
            trained.append(parameter)
    return trained


LOSS_PARTS = ("min_ade", "bc", "interaction", "off_lane", "leader_motion", "stop", "paired", "overlap")
BEST_BY = "val_minADE_5"  # the logged column best.pt is chosen by


def current_log_row(row: dict) -> dict:
    """A logged row with its validation columns in their one spelling (`val_` + measure name): a run logged
    before the measure table (`val_min_ade_5`, `val_bc`) resumes under today's names."""
    out = {}
    for key, value in row.items():
        old = key[len("val_") :] if key.startswith("val_") else None
        out[f"val_{OLD_SPELLINGS[old]}" if old in OLD_SPELLINGS else key] = value
    return out


def _pairs(nusc: NuScenes, cfg: TrainConfig, ranks: Ranks, progress: bool) -> Iterator[Batch] | None:
    """Endless batches of (factual, counterfactual) pairs for the paired loss, None when it is off."""
    if not (cfg.paired_weight or cfg.paired_overlap_weight):
        return None
    if not cfg.counterfactual_data:
        raise UserError("paired_weight / paired_overlap_weight need counterfactual_data to pair samples with")
    factual = load_split(nusc, cfg.train_split, limit=cfg.limit_train)
    data = CounterfactualPairs(factual, [counterfactual_split(f, nusc, cfg) for f in cfg.counterfactual_data])
    if len(data) < cfg.pairs_per_step:
        raise UserError(
            f"only {len(data)} counterfactual samples have their factual sample in {cfg.train_split}: "
            f"fewer than pairs_per_step ({cfg.pairs_per_step})"
        )
    if progress:
        print(f"paired loss: {len(data)} (factual, counterfactual) pairs, {cfg.pairs_per_step} a step")
    return endless_pairs(data, cfg.pairs_per_step, cfg.seed + 1000 * ranks.rank)


def _train_epoch(
    cfg: TrainConfig,
    step_model: torch.nn.Module,
    state: _RunState,
    loader: DataLoader,
    epoch: int,
    device: str,
    progress: bool,
    pairs: Iterator[Batch] | None = None,
) -> tuple[dict[str, float], int]:
    """One pass over the training data: ({loss part: mean over the steps taken}, steps skipped); with `pairs`,
    every step adds the paired counterfactual loss of one pair batch."""
    state.model.train()
    sums = dict.fromkeys(LOSS_PARTS, 0.0)
    batches = skipped = 0
    bar = tqdm(loader, desc=f"epoch {epoch + 1}/{cfg.epochs}", unit="batch", disable=not progress)
    for batch in bar:
        batch = flip_horizontal(batch, cfg.flip_probability, state.generator)
        road = road_reference(batch).to(device) if cfg.off_lane_weight else None
        batch = augment_perception(
            batch, cfg.augment, state.generator, cfg.model.bridge_lane_gaps_m, cfg.model.bridge_lost_turns
        ).to(device)
        out = step_model(batch, state.generator)
        loss, parts = training_loss(
            out,
            batch,
            cfg.bc_weight,
            cfg.interaction_weight,
            off_lane_weight=cfg.off_lane_weight,
            road=road,
            off_lane_margin_m=cfg.off_lane_margin_m,
        )
        if cfg.leader_motion_weight:
            motion = leader_motion_loss(out.leaders, batch, cfg.leader_motion_counterfactual_weight)
            loss = loss + cfg.leader_motion_weight * motion
            parts["leader_motion"] = motion.item()
        if cfg.stop_weight:
            stopping = stop_loss(out.trajectories, out.paths.inverse.flatten(), out.stop_logits, batch.y)
            loss = loss + cfg.stop_weight * stopping
            parts["stop"] = stopping.item()
        if pairs is not None:
            paired_loss, paired_parts = _paired_step(cfg, step_model, state, next(pairs), device)
            loss = loss + paired_loss
            parts.update(paired_parts)
        state.optimiser.zero_grad()
        loss.backward()
        norm = torch.nn.utils.clip_grad_norm_(state.model.parameters(), cfg.grad_clip)
        if not (torch.isfinite(loss) and torch.isfinite(norm)):
            # one bad step would turn every weight into NaN (clipping an inf norm gives 0 x inf)
            skipped += 1
            continue
        state.optimiser.step()
        for k in sums:
            sums[k] += parts.get(k, 0.0)
        batches += 1
        bar.set_postfix({k: f"{v:.2f}" for k, v in parts.items()})
    return {k: v / max(batches, 1) for k, v in sums.items()}, skipped


def _paired_step(
    cfg: TrainConfig, step_model: torch.nn.Module, state: _RunState, batch: Batch, device: str
) -> tuple[torch.Tensor, dict[str, float]]:
    """The weighted paired terms of one pair batch and their values for the log. A factual and its
    counterfactual are mirrored together and sampled from one random stream, so their difference is the
    edit's; no perception augmentation, which could hide the very agent the counterfactual is about."""
    pairs = int(batch.pairs)
    batch = flip_horizontal(batch, cfg.flip_probability, state.generator, pairs=pairs).to(device)
    out = step_model(batch, SampleStreams.paired(state.generator, pairs))
    weights = None  # with a stop head: the expected speed as the modes' probabilities give it
    if out.stop_logits is not None:
        paths = out.stop_logits.shape[0]
        sample_path = out.paths.inverse.flatten().to(out.trajectories.device)
        weights = stop_weights(out.trajectories, sample_path, out.stop_logits, paths, through_logits=True)
    change = paired_change_loss(
        out.trajectories, batch.y, pairs, weights=weights, delta=cfg.paired_huber_delta_mps
    )
    overlap = interaction_loss(out.trajectories, batch)
    loss = cfg.paired_weight * change + cfg.paired_overlap_weight * overlap
    return loss, {"paired": change.item(), "overlap": overlap.item()}


def _open_run_dir(out_dir: Path, ranks: Ranks) -> None:
    """Only once the run is accepted (a refused run leaves no empty folder behind); the main rank records the
    machine (`machine.json`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if ranks.main:
        record_machine(out_dir)


def _save_epoch(cfg: TrainConfig, state: _RunState, out_dir: Path, row: dict, epoch: int) -> None:
    """best.pt when the validation minADE_5 improved, last.pt (everything a resume needs) and the logs."""
    if row[BEST_BY] < state.best[BEST_BY]:
        state.best = dict(row)
        save_checkpoint(
            out_dir / "best.pt", state.model, epoch=epoch, best=state.best, train_config=asdict(cfg)
        )
    save_checkpoint(
        out_dir / "last.pt",
        state.model,
        epoch=epoch,
        best=state.best,
        rows=state.rows,
        optimiser=state.optimiser.state_dict(),
        scheduler=state.scheduler.state_dict(),
        generator=state.generator.get_state(),
        train_config=asdict(cfg),
    )
    _write_logs(out_dir, state.rows)


def _write_logs(out_dir: Path, rows: list[dict]) -> None:
    (out_dir / "log.json").write_text(strict_dumps([with_reasons(r) for r in rows], indent=1))
    with open(out_dir / "log.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot_curves(rows, out_dir / "curves.png")
