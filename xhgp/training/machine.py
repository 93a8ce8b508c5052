"""What a training run ran on, beside its logs (`machine.json`): two runs of one config on two CPUs need not
round alike through several epochs, so a training time or a figure is only comparable with its machine."""

from __future__ import annotations

import contextlib
import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path

import torch

MACHINE_FILE = "machine.json"


def cpu_name() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what `platform` says, else "unknown"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_facts() -> dict:
    """The CPU, ATen's kernel path (`default`, `avx2`, `avx512`...), the cores and threads, torch's version and
    the environment variables that pick the kernels."""
    return {
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "cpu": cpu_name(),
        "aten_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "cores": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "env": {
            k: os.environ[k] for k in ("ATEN_CPU_CAPABILITY", "MKL_ENABLE_INSTRUCTIONS") if k in os.environ
        },
    }


def record_machine(out_dir: Path) -> None:
    """Append this start's `machine_facts` to out_dir/machine.json (a resumed run may go on elsewhere). A file
    that is not such a list is replaced: it holds nothing a run needs."""
    path = out_dir / MACHINE_FILE
    starts = []
    with contextlib.suppress(OSError, ValueError):
        starts = json.loads(path.read_text())
    if not isinstance(starts, list):
        starts = []
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps([*starts, machine_facts()], indent=1) + "\n")
    tmp.replace(path)
