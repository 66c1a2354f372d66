"""Shared fixtures: presets are simulated once per test session."""

from __future__ import annotations

import functools

import pytest

from core import load_preset, simulate_all


@functools.lru_cache(maxsize=None)
def _traces(name: str):
    return tuple(simulate_all(load_preset(name)))


@pytest.fixture(scope="session")
def preset_traces():
    """``preset_traces(name)`` → the traces of every run of a preset (cached)."""
    return _traces
