"""The command line bounds OpenMP's spin-waiting for itself and its children, unless the user chose."""

from __future__ import annotations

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
