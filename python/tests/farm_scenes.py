"""Shared by the farm tests (OpenJD and Dask): the penumbra binary under test and a short
sequence of small scene files written by the test (generated meshes only: nothing read
from outside the repository)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# penumbra.farm without the compiled extension: python/ holds the package's sources.
if str(ROOT / "python") not in sys.path:
    sys.path.insert(0, str(ROOT / "python"))


def binary() -> str:
    """PENUMBRA_BIN, else the repository's release build (cargo build --release)."""
    p = os.environ.get("PENUMBRA_BIN") or str(ROOT / "target" / "release" / "penumbra")
    assert os.access(p, os.X_OK), f"{p}: expected the penumbra binary (cargo build --release)"
    return p


SCENE = """
[camera]
eye = [4.5, -5.0, 3.2]
look_at = [0.0, 0.0, 0.5]
fov_deg = 45
width = {width}
height = {height}

[[light]]
a = [-1.5, {ly}, 2.4]
b = [1.5, {ly}, 2.4]
intensity = 3.0
emission = "tube"

[[mesh]]
generator = "plane"
params = {{ size = [8, 8] }}
material = {{ albedo = [0.75, 0.75, 0.72] }}

[[mesh]]
generator = "box"
params = {{ min = [-0.5, -0.5, 0.0], max = [0.5, 0.5, 1.0] }}
transform = {{ rotate_deg = [0, 0, {turn}], translate = [{x}, 0.0, 0.0] }}
material = {{ albedo = [0.8, 0.6, 0.4] }}
"""


def sequence(folder: Path, frames: int = 2, width: int = 48, height: int = 32) -> list[Path]:
    """``frames`` scene files shot.0001.toml ... in ``folder``: a box turning and moving
    under a tube light."""
    paths = []
    for f in range(1, frames + 1):
        p = folder / f"shot.{f:04d}.toml"
        p.write_text(SCENE.format(width=width, height=height, ly=0.2 * f, turn=15 * f,
                                  x=0.3 * f - 0.5))
        paths.append(p)
    return paths


def single(scene: Path, out: Path, *args: str) -> bytes:
    """The image of ``penumbra render SCENE -o OUT ARGS`` on one machine, as bytes."""
    subprocess.run([binary(), "render", str(scene), "-o", str(out), "--quiet", *args],
                   check=True, capture_output=True)
    return out.read_bytes()
