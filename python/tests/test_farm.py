"""penumbra.farm.render on a Dask LocalCluster of two worker processes: the merged frames
have the bytes of the single render, and a worker killed in the middle of the job still
gives every frame, complete and identical."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

from farm_scenes import binary, sequence, single

from penumbra import farm


@pytest.fixture
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


@pytest.mark.parametrize("fmt", ["png", "exr"])
def test_merged_frames_are_the_single_render_bytes(tmp_path, client, fmt, capfd):
    scenes = sequence(tmp_path, frames=2)
    images = farm.render(scenes, client, tiles=(3, 2), out=tmp_path / "frames", format=fmt,
                         args=["--spp", "3"], threads=1, penumbra=binary())
    assert images == [tmp_path / "frames" / f"{s.stem}.{fmt}" for s in scenes]
    for s, img in zip(scenes, images):
        assert img.read_bytes() == single(s, tmp_path / f"one.{fmt}", "--spp", "3"), s
    # The progress bar, and no parts left behind.
    assert "14/14" in capfd.readouterr().err
    assert list((tmp_path / "frames" / "parts").iterdir()) == []


def test_a_worker_killed_mid_job_still_gives_the_whole_identical_frames(tmp_path, client):
    # Tiles that take a while (sampled shadows, many samples), so that the job is in
    # flight when a worker dies.
    args = ["--shadows", "sampled", "--samples", "4096", "--spp", "4"]
    scenes = sequence(tmp_path, frames=2, width=64, height=48)
    parts = tmp_path / "parts"
    result: dict = {}

    def run():
        try:
            result["images"] = farm.render(scenes, client, tiles=(4, 2),
                                           out=tmp_path / "frames", parts=parts, args=args,
                                           threads=1, penumbra=binary(), progress=False,
                                           keep_parts=True)
        except BaseException as e:  # noqa: BLE001 - reported below
            result["error"] = e

    t = threading.Thread(target=run)
    t.start()
    # Wait for a render task on a worker, then kill that worker's process.
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        for worker, keys in client.processing().items():
            if any("penumbra-render" in str(k) for k in keys):
                victim = worker
                break
        time.sleep(0.02)
    assert victim is not None, "no render task ever ran"
    pid = client.run(os.getpid, workers=[victim])[victim]
    done_before = len(list(parts.glob("*.exr"))) if parts.exists() else 0
    os.kill(pid, signal.SIGKILL)
    t.join(timeout=300)
    assert not t.is_alive(), "the job did not finish after the worker was killed"
    assert "error" not in result, result.get("error")
    # The worker did die (its nanny started a new one, at another address).
    assert victim not in client.scheduler_info()["workers"]
    # The kill came mid-job: tiles were still to be rendered.
    assert done_before < 16, done_before
    assert sorted(p.name for p in parts.iterdir()) == sorted(
        f"{s.stem}.tile{k}.exr" for s in scenes for k in range(8))
    for s, img in zip(scenes, result["images"]):
        assert img.read_bytes() == single(s, tmp_path / "one.png", *args), s


def test_bad_arguments_are_refused_by_name(tmp_path, client):
    scenes = sequence(tmp_path, frames=1)
    with pytest.raises(ValueError, match="tiles=\\(0, 2\\)"):
        farm.render(scenes, client, tiles=(0, 2), penumbra=binary())
    with pytest.raises(ValueError, match="format='tif'"):
        farm.render(scenes, client, format="tif", penumbra=binary())
    with pytest.raises(ValueError, match="'--crop'"):
        farm.render(scenes, client, args=["--crop", "0,0,2,2"], penumbra=binary())
    with pytest.raises(FileNotFoundError, match="/nonexistent/penumbra"):
        farm.render(scenes, client, penumbra="/nonexistent/penumbra")
    # A render that fails on the workers: its error, with penumbra's message, after the
    # retries.
    with pytest.raises(RuntimeError, match="--samples 0: expected"):
        farm.render(scenes, client, tiles=(1, 1), out=tmp_path / "f", retries=1,
                    args=["--shadows", "sampled", "--samples", "0"], penumbra=binary(),
                    progress=False)
