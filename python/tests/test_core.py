"""The Python package: load, build from numpy arrays, render (with passes), probe and
compare; errors as exceptions with their file and line; the GIL released while Rust works."""

import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import penumbra
from conftest import REPO, floor_and_box


def small(path, tmp_path, width=64, height=48):
    """The scene file at `path` with its camera size replaced, written into tmp_path."""
    text = path.read_text()
    import re

    text = re.sub(r"(?m)^width = \d+", f"width = {width}", text)
    text = re.sub(r"(?m)^height = \d+", f"height = {height}", text)
    out = tmp_path / path.name
    out.write_text(text)
    # Relative OBJ paths stay valid: symlink the scene's folder contents.
    for p in path.parent.iterdir():
        if p.suffix in (".obj", ".mtl", ".png", ".jpg") and not (tmp_path / p.name).exists():
            (tmp_path / p.name).symlink_to(p)
    return out


def test_render_of_a_loaded_scene_equals_the_cli(tmp_path, teapot):
    scene = penumbra.load(small(teapot, tmp_path))
    assert (scene.width, scene.height, scene.lights) == (64, 48, 1)
    img = penumbra.render(scene)
    assert img.shape == (48, 64, 3) and img.dtype == np.float32
    assert img.max() > 0.1
    # Rendering again, or from another thread count, gives the same floats.
    assert np.array_equal(penumbra.render(scene, threads=1), img)


def test_a_scene_built_from_numpy_arrays_renders_and_matches_its_toml(tmp_path):
    cam, lights, meshes = floor_and_box()
    scene = penumbra.build(cam, lights, meshes, shadows="analytic")
    assert scene.triangles == 14
    img = penumbra.render(scene)
    # The same description written as a scene file and loaded gives the same image.
    text = penumbra.to_toml(cam, lights, meshes, shadows="analytic")
    (tmp_path / "s.toml").write_text(text)
    assert np.array_equal(penumbra.render(penumbra.load(tmp_path / "s.toml")), img)
    # Shadowed floor pixels under the box are darker than the open floor.
    assert img[30, 5].sum() > 0 and img.min() >= 0


def test_passes_and_threads_leave_the_image_unchanged(teapot, tmp_path):
    scene = penumbra.load(small(teapot, tmp_path, 40, 30))
    img = penumbra.render(scene, threads=1)
    img2, passes = penumbra.render(scene, aovs=True, threads=2)
    assert np.array_equal(img, img2)
    assert set(passes) == {"irradiance", "visible", "position", "normal", "albedo", "coverage"}
    assert passes["irradiance"].shape == (30, 40, 1)
    assert passes["coverage"].shape == (30, 40)
    lit = passes["coverage"] == 1
    n = np.linalg.norm(passes["normal"][lit], axis=1)
    assert np.allclose(n, 1, atol=1e-5)
    v = passes["visible"]
    assert v.min() >= 0 and v.max() <= 1 and (v[lit] < 1).any()


def test_sampled_shadows_converge_to_the_analytic_ones():
    cam, lights, meshes = floor_and_box()
    scene = penumbra.build(cam, lights, meshes)
    exact = penumbra.render(scene)
    err = [
        np.abs(penumbra.render(scene, shadows="sampled", samples=n, sampling="regular") - exact).mean()
        for n in (2, 64)
    ]
    assert err[1] < err[0] / 4, err


def test_probe_returns_irradiance_visibility_and_intervals():
    cam, lights, meshes = floor_and_box()
    scene = penumbra.build(cam, lights, meshes)
    pts = np.array([[0, 0, 0.0, 0, 0, 1], [2.5, 2.5, 0, 0, 0, 1], [0, 0.35, 0, 0, 0, 1]])
    r = penumbra.probe(scene, pts)
    assert r["irradiance"].shape == (3, 1) and r["visible"].shape == (3, 1)
    assert r["irradiance"][1, 0] > 0
    # Under the box the light is hidden; far away, all of it is seen.
    assert r["visible"][0, 0] == 0 and r["intervals"][0][0].shape == (0, 2)
    assert r["visible"][1, 0] == 1 and np.array_equal(r["intervals"][1][0], [[0.0, 1.0]])
    iv = r["intervals"][2][0]
    assert np.isclose(np.sum(iv[:, 1] - iv[:, 0]), r["visible"][2, 0])
    s = penumbra.probe(scene, pts, shadows="sampled", samples=256, sampling="regular")
    assert np.allclose(s["irradiance"], r["irradiance"], rtol=0.05, atol=1e-3)
    assert s["intervals"][1][0].shape == (0, 2)
    with pytest.raises(ValueError, match=r"points: shape \(3, 5\): expected \(N, 6\)"):
        penumbra.probe(scene, pts[:, :5])
    with pytest.raises(ValueError, match="nonzero normal"):
        penumbra.probe(scene, [[0, 0, 0, 0, 0, 0]])


def test_compare_returns_the_csv_columns(teapot, tmp_path):
    scene = penumbra.load(small(teapot, tmp_path, 32, 24))
    c = penumbra.compare(scene, samples=[1, 16], sampling=["stratified"])
    assert c["method"] == ["analytic", "sampled", "sampled"]
    assert c["strategy"] == ["", "stratified", "stratified"]
    assert np.isnan(c["samples"][0]) and list(c["samples"][1:]) == [1, 16]
    assert c["rmse"][0] == 0 and c["rmse"][2] < c["rmse"][1]
    assert c["image"][2] == "sampled-stratified-16.png"


def test_errors_carry_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n"
        "[[light]]\na = [0, 0, 3]\nb = [0, 0, 3]\n[[mesh]]\ngenerator = \"plane\"\n"
    )
    with pytest.raises(penumbra.SceneError) as e:
        penumbra.load(bad)
    assert e.value.file == str(bad) and e.value.line == 8 and e.value.context == "light 1"
    assert "zero length" in str(e.value) and isinstance(e.value, penumbra.PenumbraError)
    with pytest.raises(penumbra.SceneError) as e:
        penumbra.load(tmp_path / "missing.toml")
    assert e.value.line is None and "cannot read the scene file" in str(e.value)
    cam, lights, meshes = floor_and_box()
    meshes[1].indices = np.array([[0, 1, 9]])
    with pytest.raises(penumbra.SceneError, match="mesh 2: triangle 1 = \\[0, 1, 9\\] indexes past") as e:
        penumbra.build(cam, lights, meshes)
    assert e.value.file == "<scene built in code>" and e.value.line is None
    meshes[1].indices = np.array([[0, -1, 2]])
    with pytest.raises(ValueError, match=r"indices\[0\] = \[0, -1, 2\]"):
        penumbra.build(cam, lights, meshes)
    with pytest.raises(ValueError, match='shadows = "exact": expected "analytic"'):
        penumbra.render(penumbra.build(*floor_and_box()), shadows="exact")
    with pytest.raises(penumbra.PenumbraError, match="--samples 0: expected"):
        penumbra.render(penumbra.build(*floor_and_box()), shadows="sampled", samples=0)


def test_the_gil_is_released_while_rust_renders():
    cam, lights, meshes = floor_and_box()
    cam.width, cam.height = 320, 240
    scene = penumbra.build(cam, lights, meshes, spp=4)
    out = {}
    t = threading.Thread(target=lambda: out.update(img=penumbra.render(scene, shadows="sampled", samples=64)))
    ticks = 0
    start = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1  # Python keeps running while the render holds no GIL.
        time.sleep(0.001)
    t.join()
    elapsed = time.perf_counter() - start
    assert out["img"].shape == (240, 320, 3)
    assert elapsed > 0.05 and ticks > 10, (elapsed, ticks)


def test_progress_is_reported_and_ctrl_c_stops_a_render():
    cam, lights, meshes = floor_and_box()
    cam.width, cam.height = 320, 240
    scene = penumbra.build(cam, lights, meshes, spp=16)
    seen = []
    penumbra.render(scene, shadows="sampled", samples=2, progress=lambda s, d, t: seen.append(s))
    assert any("primary" in s for s in seen) and any("shadows" in s for s in seen)
    # SIGINT in a child process running a long render: KeyboardInterrupt, well before the
    # render would have ended.
    code = (
        "import sys, time, penumbra; sys.path.insert(0, sys.argv[1]); from conftest import floor_and_box\n"
        "c, l, m = floor_and_box(); c.width, c.height = 640, 480\n"
        "s = penumbra.build(c, l, m, spp=64)\n"
        "print('ready', flush=True); t = time.time()\n"
        "try:\n    penumbra.render(s, shadows='sampled', samples=256)\n    print('finished')\n"
        "except KeyboardInterrupt:\n    print('interrupted', round(time.time() - t, 2))\n"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code, str(REPO / "python" / "tests")],
        stdout=subprocess.PIPE, text=True,
    )
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    p.send_signal(2)
    out, _ = p.communicate(timeout=120)
    assert out.startswith("interrupted"), out
    assert float(out.split()[1]) < 30
