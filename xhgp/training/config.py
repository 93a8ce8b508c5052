"""The training configuration: every hyper-parameter in one YAML file (see configs/town.yaml)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path

import yaml

from xhgp.errors import UserError, suggest
from xhgp.model.config import ModelConfig
from xhgp.training.augment import PerceptionAugmentation


@dataclass(frozen=True)
class TrainConfig:
    dataroot: str | None = None  # None: the shipped demo town
    version: str | None = None
    train_split: str = "train"
    val_split: str = "train_val"
    limit_train: int | None = None  # first N tokens of a split (quick runs)
    limit_val: int | None = None
    epochs: int = 20
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 0.01
    lr_step_epochs: int = 10  # StepLR period
    lr_gamma: float = 0.5
    bc_weight: float = 0.5
    interaction_weight: float = 0.0  # every sampled trajectory's overlap with agents whose future is known
    off_lane_weight: float = 0.0  # every sampled trajectory's metres beyond off_lane_margin_m from the lanes
    off_lane_margin_m: float = 2.0  # from a lane centreline pose (half a 3.5 m lane + the poses' spacing)
    # the paired counterfactual loss (xhgp/model/paired_loss.py): per step, pairs_per_step factual samples
    # with one of their counterfactuals from counterfactual_data; paired_weight x the Huber loss of the
    # predicted against the simulated change of expected speed at 2/4/6 s, paired_overlap_weight x the
    # counterfactuals' sampled trajectories driving into agents whose simulated future is known
    paired_weight: float = 0.0
    paired_overlap_weight: float = 0.0
    pairs_per_step: int = 8
    grad_clip: float = 10.0
    flip_probability: float = 0.5  # horizontal-flip augmentation, training only
    seed: int = 0
    workers: int = 2  # extraction processes
    model: ModelConfig = field(default_factory=ModelConfig)
    augment: PerceptionAugmentation = field(default_factory=PerceptionAugmentation)  # perception errors, off
    # folders written by `xhgp cf training-data` (re-simulated counterfactual samples), added to train_split
    counterfactual_data: tuple[str, ...] = ()
    # more town dataroots (other street layouts, `xhgp synth --layout`) whose train_split joins training;
    # validation stays on `dataroot`'s val_split
    extra_dataroots: tuple[str, ...] = ()
    # fine-tuning: a checkpoint (a file or a shipped name, `xhgp-town`) whose weights start a new run; its
    # model config must equal `model`. The optimiser and the learning-rate schedule start afresh.
    init_checkpoint: str | None = None
    # false: every part but the decoder starts from init_checkpoint, the decoder afresh, so a run can swap the
    # decoder (model.decoder may then differ from the checkpoint's; nothing else may)
    init_decoder: bool = True


def _typed(name: str, value: object, default: object, path: str) -> object:
    """`value` checked against the type of the field's default."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise UserError(f"{path}: {name} must be true or false, found {value!r}")
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{path}: {name} must be a number, found {value!r}")
        if isinstance(default, int) and not isinstance(value, int):
            raise UserError(f"{path}: {name} must be a whole number, found {value!r}")
        return float(value) if isinstance(default, float) else value
    if isinstance(default, str) and not isinstance(value, str):
        raise UserError(f"{path}: {name} must be text, found {value!r}")
    return value


def _folders(value: object, path: str, name: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise UserError(f"{path}: {name} must be a folder or a list of folders, found {value!r}")
    return tuple(value)


def _build(cls: type, data: dict, path: str, prefix: str = "") -> object:
    if not isinstance(data, dict):
        raise UserError(
            f"{path}: {prefix or 'the file'} must be a mapping of keys, found {type(data).__name__}"
        )
    known = {f.name: f for f in fields(cls)}
    unknown = [k for k in data if k not in known]
    if unknown:
        hint = suggest(unknown[0], known)
        raise UserError(
            f"{path}: unknown key {prefix}{unknown[0]!r}"
            + (f" (did you mean {hint}?)" if hint else "")
            + f"; keys: {', '.join(known)}"
        )
    values = {}
    for name, value in data.items():
        if name in ("counterfactual_data", "extra_dataroots"):
            values[name] = _folders(value, path, f"{prefix}{name}")
            continue
        if name == "init_checkpoint" and value is not None and not isinstance(value, str):
            raise UserError(f"{path}: init_checkpoint must be a checkpoint file or name, found {value!r}")
        default = known[name].default if known[name].default is not dataclasses.MISSING else None
        factory = known[name].default_factory
        if factory is not dataclasses.MISSING and dataclasses.is_dataclass(factory):
            values[name] = _build(factory, value, path, f"{name}.")  # a nested section: model, augment
        elif default is not None and value is not None:
            values[name] = _typed(f"{prefix}{name}", value, default, path)
        else:
            values[name] = value
    try:
        return cls(**values)
    except ValueError as exc:  # a value the type allows but the model cannot use
        raise UserError(f"{path}: {prefix.rstrip('.') or 'the file'}: {exc}") from None


def load_train_config(path: str | Path) -> TrainConfig:
    """A TrainConfig from YAML (safe loader); a bad file gives one clear error naming the key."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise UserError(f"config {path} not found") from None
    except yaml.YAMLError as exc:
        raise UserError(f"config {path} is not valid YAML: {exc}") from None
    return _build(TrainConfig, data, str(path))
