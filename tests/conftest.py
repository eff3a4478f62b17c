"""Test-session setup: headless offscreen rendering must be chosen before MuJoCo is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")
