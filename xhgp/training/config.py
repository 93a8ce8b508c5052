"""The training configuration: every hyper-parameter in one YAML file (see configs/town.yaml).

A config is read like a scenario file (`xhgp.yaml_source`: the safe loader, duplicate keys refused, size and
nesting bounded, every value located) and checked against the dataclasses below: every problem of a file is
reported at once, each with its file:line:column, and every number must lie in its range (`RANGES`). The
published schema for editors, `configs/train-config.schema.json`, is made from the same tables
(`train_config_schema`, written by `python -m xhgp.training.config`; a test holds the two equal).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

from xhgp.model.config import CHOICE_FIELDS, DECODERS, ModelConfig
from xhgp.model.paired_loss import HUBER_DELTA_MPS
from xhgp.problems import DocumentPath, Problem, ScenarioError, suggest
from xhgp.training.augment import PerceptionAugmentation
from xhgp.yaml_source import Source, load_source


@dataclass(frozen=True)
class TrainConfig:
    """Every hyper-parameter of a training run (a config file's keys); `load_config` reads and checks one."""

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
    # the leaders' predicted acceleration against their known futures' (model.leader_motion: predicted;
    # xhgp/model/leader_motion_loss.py)
    leader_motion_weight: float = 0.0
    # each counterfactual sample's leaders in that term, against a recorded sample's 1
    leader_motion_counterfactual_weight: float = 1.0
    # the stop head's cross-entropy against the known outcome (model.stop_calibration;
    # xhgp/model/stop_calibration.py)
    stop_weight: float = 0.0
    off_lane_margin_m: float = 2.0  # from a lane centreline pose (half a 3.5 m lane + the poses' spacing)
    # the paired counterfactual loss (xhgp/model/paired_loss.py): per step, pairs_per_step factual samples
    # with one of their counterfactuals from counterfactual_data; paired_weight x the Huber loss of the
    # predicted against the simulated change of expected speed at 2/4/6 s, paired_overlap_weight x the
    # counterfactuals' sampled trajectories driving into agents whose simulated future is known
    paired_weight: float = 0.0
    paired_overlap_weight: float = 0.0
    pairs_per_step: int = 8
    # where the paired loss turns from squared to absolute (m/s; the Huber loss over it): at the default a
    # missed change of 0.1 m/s pulls a tenth as hard as one of 1 m/s, so edits that should change nothing
    # barely count; at 0.1 both pull alike
    paired_huber_delta_mps: float = HUBER_DELTA_MPS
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
    # the parameters trained, by name prefix (decoder.leader_motion); empty: all. The others keep the weights
    # they start with, so a fine-tune can grow a checkpoint by one part and leave the rest as it was
    train_only: tuple[str, ...] = ()


# (lowest, highest, whether the lowest is excluded) of every number of a config; None: unbounded
RANGES: dict[str, tuple[float | None, float | None, bool]] = {
    "limit_train": (0, None, False),
    "limit_val": (0, None, False),
    "epochs": (1, None, False),
    "batch_size": (1, None, False),
    "lr": (0, None, True),
    "weight_decay": (0, None, False),
    "lr_step_epochs": (1, None, False),
    "lr_gamma": (0, None, True),
    "bc_weight": (0, None, False),
    "interaction_weight": (0, None, False),
    "off_lane_weight": (0, None, False),
    "leader_motion_weight": (0, None, False),
    "leader_motion_counterfactual_weight": (0, None, False),
    "stop_weight": (0, None, False),
    "off_lane_margin_m": (0, None, False),
    "paired_weight": (0, None, False),
    "paired_overlap_weight": (0, None, False),
    "pairs_per_step": (1, None, False),
    "paired_huber_delta_mps": (0, None, True),
    "grad_clip": (0, None, True),
    "flip_probability": (0, 1, False),
    "seed": (0, None, False),
    "workers": (1, None, False),
    "model.hidden": (1, None, False),
    "model.layers": (0, None, False),
    "model.path_attention": (1, None, False),
    "model.path_heads": (1, None, False),
    "model.latent": (1, None, False),
    "model.modes": (1, 25, False),
    "model.max_steps": (1, None, False),
    "model.samples_train": (1, None, False),
    "model.samples_eval": (1, None, False),
    "model.kmeans_iterations": (1, None, False),
    "model.residual_along_m": (0, None, True),
    "model.residual_across_m": (0, None, True),
    "model.residual_acceleration_mps2": (0, None, True),
    **{f"augment.{f.name}": (0, 1, False) for f in fields(PerceptionAugmentation) if f.type == "float"},
    "augment.history_noise_std_m": (0, None, False),
}
CHOICES = {
    "model.probabilities": ("fraction", "rank"),
    "model.decoder": DECODERS,
    **{f"model.{name}": values for name, (values, _, _) in CHOICE_FIELDS.items()},
}
FOLDER_LISTS = ("counterfactual_data", "extra_dataroots")
TEXT_LISTS = ("train_only",)
TEXTS = {
    "dataroot": "a folder",
    "version": "a dataset version",
    "init_checkpoint": "a checkpoint file or name",
}
MAX_NAME = 255  # characters of one file or folder name on the usual filesystems


def _number_problem(key: str, value: float) -> str | None:
    """Why `value` is out of `key`'s range, or None."""
    low, high, exclusive = RANGES.get(key, (None, None, False))
    if not math.isfinite(value):
        return f"{key} must be a finite number, found {value!r}"
    if low is not None and (value <= low if exclusive else value < low):
        return f"{key} must be {'above' if exclusive else 'at least'} {low:g}, found {value!r}"
    if high is not None and value > high:
        return f"{key} must be at most {high:g}, found {value!r}"
    return None


def _typed(key: str, value: object, default: object) -> tuple[object, str | None]:
    """(`value` as the field's type, None) or (None, what is wrong with it), for a field whose default is
    `default` (None: an optional whole number, or an optional text)."""
    if isinstance(default, bool):
        return (
            (value, None)
            if isinstance(value, bool)
            else (None, f"{key} must be true or false, found {value!r}")
        )
    whole = isinstance(default, int) or (default is None and key.startswith("limit_"))
    if isinstance(default, (int, float)) or whole:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, f"{key} must be a number, found {value!r}"
        if whole and not isinstance(value, int):
            return None, f"{key} must be a whole number, found {value!r}"
        return (float(value) if isinstance(default, float) else value), _number_problem(key, value)
    if isinstance(default, str) or default is None:
        if not isinstance(value, str):
            return None, f"{key} must be {TEXTS.get(key, 'text')}, found {value!r}"
        if key in CHOICES and value not in CHOICES[key]:
            return None, f"{key} must be one of {', '.join(CHOICES[key])}, found {value!r}"
        return value, _path_problem(key, value)
    return value, None


def _path_problem(key: str, value: str) -> str | None:
    """Why a text that names a file or folder cannot name one (NUL, control characters, an overlong name)."""
    if any(ord(c) < 32 for c in value):
        return f"{key} holds a control character (a newline?): {value!r}"
    longest = max((len(part) for part in Path(value).parts), default=0)
    if longest > MAX_NAME:
        return f"{key}: a file or folder name of {longest} characters; the limit is {MAX_NAME}"
    return None


def _folders(value: object, key: str) -> tuple[tuple[str, ...] | None, str | None]:
    folders = _text_list(value)
    if folders is None:
        return None, f"{key} must be a folder or a list of folders, found {value!r}"
    for v in folders:
        problem = _path_problem(key, v)
        if problem:
            return None, problem
    return folders, None


def _texts(value: object, key: str) -> tuple[tuple[str, ...] | None, str | None]:
    texts = _text_list(value)
    if texts is None or not all(texts):
        return None, f"{key} must be a name or a list of names, found {value!r}"
    return texts, None


def _text_list(value: object) -> tuple[str, ...] | None:
    """A text or a list of texts as a tuple, or None when `value` is neither."""
    if isinstance(value, str):
        return (value,)
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return tuple(value)
    return None


def _build(cls: type, data: object, source: Source, problems: list[Problem], at: DocumentPath = ()) -> object:
    """`cls` from the mapping `data` found at `at` in `source`; every problem is added to `problems` (the
    result is then None)."""
    prefix = "".join(f"{p}." for p in at)
    if not isinstance(data, dict):
        what = prefix.rstrip(".") or "the file"
        problems.append(source.problem(at, f"{what} must be a mapping of keys, found {type(data).__name__}"))
        return None
    known = {f.name: f for f in fields(cls)}
    values, bad = {}, False
    for name, value in data.items():
        key = f"{prefix}{name}"
        if name not in known:
            problems.append(
                source.problem((*at, name), f"unknown key {key!r}", suggestion=suggest(str(name), known))
            )
            bad = True
            continue
        default = known[name].default if known[name].default is not dataclasses.MISSING else None
        factory = known[name].default_factory
        if factory is not dataclasses.MISSING and dataclasses.is_dataclass(factory):
            built = _build(factory, value, source, problems, (*at, name))  # a nested section: model, augment
            bad |= built is None
            values[name] = built
            continue
        if name in FOLDER_LISTS:
            typed, problem = _folders(value, key)
        elif name in TEXT_LISTS:
            typed, problem = _texts(value, key)
        elif value is None and default is None:
            typed, problem = None, None
        else:
            typed, problem = _typed(key, value, default)
        if problem:
            problems.append(source.problem((*at, name), problem))
            bad = True
        values[name] = typed
    if bad:
        return None
    try:
        return cls(**values)
    except ValueError as exc:  # a value the type allows but the model cannot use (path_heads, modes, ...)
        problems.append(source.problem(at, str(exc) if at else f"the file: {exc}"))  # `at` names the section
        return None


def load_train_config(path: str | Path) -> TrainConfig:
    """A TrainConfig from YAML; every problem of the file at once, each located (one ScenarioError)."""
    source = load_source(path)
    data = {} if source.data is None else source.data
    problems: list[Problem] = []
    config = _build(TrainConfig, data, source, problems)
    if problems or config is None:
        raise ScenarioError(problems)
    return config


def train_config_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a training config, made from the dataclasses and RANGES."""

    def section(cls: type, prefix: str) -> dict:
        props = {}
        for f in fields(cls):
            key = f"{prefix}{f.name}"
            factory = f.default_factory
            if factory is not dataclasses.MISSING and dataclasses.is_dataclass(factory):
                props[f.name] = section(factory, f"{key}.")
                continue
            props[f.name] = _field_schema(key, f.default)
        return {"type": "object", "additionalProperties": False, "properties": props}

    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://xhgp.example/schema/train-config-1.schema.json",
        "title": "xhgp train --config",
        **section(TrainConfig, ""),
    }


def _field_schema(key: str, default: object) -> dict:
    if key.split(".")[-1] in FOLDER_LISTS + TEXT_LISTS:
        return {"anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]}
    if isinstance(default, bool):
        return {"type": "boolean"}
    whole = isinstance(default, int) or (default is None and key.startswith("limit_"))
    if isinstance(default, (int, float)) or whole:
        out: dict = {"type": "integer" if whole else "number"}
        low, high, exclusive = RANGES.get(key, (None, None, False))
        if low is not None:
            out["exclusiveMinimum" if exclusive else "minimum"] = low
        if high is not None:
            out["maximum"] = high
        return {"anyOf": [out, {"type": "null"}]} if default is None else out
    if key in CHOICES:
        return {"enum": list(CHOICES[key])}
    return {"type": ["string", "null"]} if default is None else {"type": "string"}


SCHEMA_FILE = Path(__file__).resolve().parents[2] / "configs" / "train-config.schema.json"


if __name__ == "__main__":  # python -m xhgp.training.config: write the published schema
    SCHEMA_FILE.write_text(json.dumps(train_config_schema(), indent=2) + "\n")
    print(f"wrote {SCHEMA_FILE}")
