"""Fixtures of the DSL tests."""

from __future__ import annotations

import pytest

from dsl.compiler import SceneProvider


@pytest.fixture(scope="module")
def provider(demo_cache):
    """A scene provider over the shipped demo town (its extraction cache made once per session)."""
    return SceneProvider()
