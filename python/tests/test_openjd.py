"""The OpenJD job template of ``penumbra farm-template``: valid for ``openjd check``, and
run locally by ``openjd run`` (both steps: the frame x tile renders, then the merges), it
gives the bytes of each frame rendered on one machine."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from farm_scenes import binary, sequence, single


def openjd() -> str:
    # The openjd of this interpreter's environment, else the PATH's.
    here = Path(sys.executable).parent / "openjd"
    p = str(here) if here.exists() else shutil.which("openjd")
    assert p, "openjd: expected openjd-cli installed (python/requirements-test.txt)"
    return p


def template(tmp: Path, scenes: list[Path], *more: str) -> Path:
    job = tmp / "job.yaml"
    r = subprocess.run([binary(), "farm-template", *map(str, scenes), "-o", str(job),
                        "--parts-dir", str(tmp / "parts"), "--out-dir", str(tmp / "frames"),
                        *more], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return job


@pytest.mark.parametrize("fmt", ["png", "exr"])
def test_openjd_runs_the_template_to_the_single_render_bytes(tmp_path, fmt):
    scenes = sequence(tmp_path, frames=2)
    job = template(tmp_path, scenes, "--tiles", "3x2", "--format", fmt, "--", "--spp", "2")
    text = job.read_text()
    assert "specificationVersion: jobtemplate-2023-09" in text
    assert '"--crop", "{{Task.Param.Crop}}"' in text
    r = subprocess.run([openjd(), "check", str(job)], capture_output=True, text=True)
    assert r.returncode == 0 and "passes validation" in r.stdout, r.stdout + r.stderr
    r = subprocess.run([openjd(), "run", str(job), "--step", "Merge", "--run-dependencies"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    # 2 frames x 6 tiles, then 2 merges.
    assert "Chunks run: 14" in r.stdout, r.stdout[-2000:]
    for s in scenes:
        merged = (tmp_path / "frames" / f"{s.stem}.{fmt}").read_bytes()
        assert merged == single(s, tmp_path / f"one-{s.stem}.{fmt}", "--spp", "2"), s


def test_one_task_of_the_template_renders_one_tile(tmp_path):
    scenes = sequence(tmp_path, frames=1)
    job = template(tmp_path, scenes, "--tiles", "2x2")
    r = subprocess.run([openjd(), "run", str(job), "--step", "Render",
                        "-tp", "Frame=shot.0001", "-tp", f"Scene={scenes[0]}", "-tp", "Tile=3",
                        "-tp", "Crop=24,16,48,32"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    assert sorted(p.name for p in (tmp_path / "parts").iterdir()) == ["shot.0001.tile3.exr"]


def test_the_template_refuses_a_sequence_of_two_sizes(tmp_path):
    a = sequence(tmp_path, frames=1)[0]
    b = tmp_path / "other.toml"
    b.write_text(a.read_text().replace("width = 48", "width = 50"))
    r = subprocess.run([binary(), "farm-template", str(a), str(b), "-o",
                        str(tmp_path / "job.yaml")], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert f"{b}: a 50x32 image: expected 48x32, the size of {a}" in r.stderr, r.stderr
    assert not (tmp_path / "job.yaml").exists()
    r = subprocess.run([binary(), "farm-template", str(a), "-o", str(tmp_path / "job.yaml"),
                        "--", "--spp", "2", "-o", "x.png"], capture_output=True, text=True)
    assert r.returncode == 2 and '"-o" after --: expected render flags other than' in r.stderr
    assert not (tmp_path / "job.yaml").exists()
