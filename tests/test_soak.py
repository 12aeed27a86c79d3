"""scripts/soak.py at a small step count: resident memory stays flat over env steps and make/reset/close cycles
(the full 1e6-step soak is run by hand; see the script)."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

_PATH = pathlib.Path(__file__).resolve().parents[1] / "scripts" / "soak.py"
_spec = importlib.util.spec_from_file_location("soak", _PATH)
soak = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(soak)


@pytest.mark.parametrize("env", ["joint", "cartesian"])
@pytest.mark.bars
def test_resident_memory_is_flat_over_env_steps(env):
    """6000 env steps (10–12 episodes): the RSS slope over the second half is within the bar (10 MiB per 1e6 steps);
    the observation's pin.Quaternion(R) leak (0.16 KiB per step) made it ~16 MiB per 1e5. The first episodes'
    one-off allocations (JointTracking: 0.7 MiB) are before the half; RSS after malloc_trim keeps allocator noise out.
    The tracking envs only: PegInHole and VisualServo are soaked by hand (docs/development.md's soak run; 6000 of
    their steps would take minutes here)."""
    result = soak.soak_steps(env, 6000, 500, trim=True, echo=lambda *a, **k: None)
    assert result["slope_mib_per_1e5"] <= soak.BAR_MIB_PER_1E6 / 10, result["rss"]


@pytest.mark.bars
def test_resident_memory_is_flat_over_make_reset_close_cycles():
    """RSS after malloc_trim: the untrimmed RSS of 30 cycles varied from +1.1 to +18.7 MiB between runs (freed heap the
    allocator keeps), which made the test flaky."""
    result = soak.soak_cycles("cartesian", 30, 10, echo=lambda *a, **k: None, trim=True)
    assert result["growth_mib"] <= 1.0, result["rss"]
