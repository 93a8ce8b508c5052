"""The command line bounds OpenMP's spin-waiting and keeps freed memory for reuse, for itself and its
children, unless the user chose."""

from __future__ import annotations

import subprocess
import sys

from xhgp.allocator import MMAP_THRESHOLD_BYTES, TRIM_THRESHOLD_BYTES, keep_freed_memory
from xhgp.cli import SPIN_COUNT, bound_spinning


def test_the_spin_bound_is_set_when_the_user_chose_nothing():
    environ = {"PATH": "/bin"}
    bound_spinning(environ)
    assert environ == {"PATH": "/bin", "GOMP_SPINCOUNT": SPIN_COUNT}


def test_the_users_own_waiting_policy_wins():
    for chosen in ({"GOMP_SPINCOUNT": "300000"}, {"OMP_WAIT_POLICY": "ACTIVE"}):
        environ = dict(chosen)
        bound_spinning(environ)
        assert environ == chosen


def test_freed_memory_is_kept_for_this_process_and_its_children():
    environ = {"PATH": "/bin"}
    assert keep_freed_memory(environ)  # glibc: this machine and CI
    assert environ == {
        "PATH": "/bin",
        "MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD_BYTES),
        "MALLOC_TRIM_THRESHOLD_": str(TRIM_THRESHOLD_BYTES),
    }
    child = subprocess.run(
        [sys.executable, "-c", "import os; print(os.environ['MALLOC_TRIM_THRESHOLD_'])"],
        env=environ,
        capture_output=True,
        text=True,
        check=True,
    )
    assert child.stdout.strip() == str(TRIM_THRESHOLD_BYTES)


def test_the_users_own_malloc_settings_win():
    for chosen in ({"MALLOC_TRIM_THRESHOLD_": "0"}, {"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=0"}):
        environ = dict(chosen)
        assert not keep_freed_memory(environ)
        assert environ == chosen
