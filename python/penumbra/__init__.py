"""penumbra: exact analytic soft shadows from linear lights, from Python.

Load a TOML scene file or build one from numpy arrays, render it to a linear float32
image (with per-pixel passes on request), probe shadows at points and compare the
analytic shadows with Embree point sampling::

    import penumbra
    scene = penumbra.load("scenes/teapot-grid.toml")
    image = penumbra.render(scene)                  # (H, W, 3) float32, linear RGB
    image, passes = penumbra.render(scene, aovs=True)

The work runs in Rust with the GIL released; Ctrl-C stops a render (KeyboardInterrupt).
Library errors raise :class:`PenumbraError` (:class:`SceneError` for scenes), whose
``file``, ``line`` and ``column`` say where the fault is. docs/python.md has the details;
``penumbra.usd`` reads USD stages (docs/usd.md).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import PASS_NAMES, Builder, PenumbraError, Scene, SceneError

__all__ = [
    "PASS_NAMES",
    "Builder",
    "Camera",
    "Light",
    "Mesh",
    "PenumbraError",
    "Scene",
    "SceneError",
    "build",
    "compare",
    "load",
    "probe",
    "render",
    "to_toml",
]

Vec3 = Tuple[float, float, float]
PathLike = Union[str, "os.PathLike[str]"]
Progress = Union[bool, Callable[[str, int, int], Any], None]


def load(path: PathLike) -> Scene:
    """Loads a TOML scene file (README, "Scene files"); raises SceneError with the file,
    line and column of the fault."""
    return _native.load(os.fspath(path))


@dataclass
class Camera:
    """A pinhole camera at ``eye`` looking at ``look_at``, ``width`` x ``height`` pixels,
    with ``up`` (default +z) and a vertical field of view ``fov_deg`` (default 40)."""

    eye: Vec3
    look_at: Vec3
    width: int
    height: int
    up: Optional[Vec3] = None
    fov_deg: Optional[float] = None


@dataclass
class Light:
    """A linear light from ``a`` to ``b``: ``intensity`` I0 per unit length, linear RGB
    ``color``, ``emission`` "isotropic" (default) or "tube", lamp ``radius`` (0: not drawn;
    default 1% of the length)."""

    a: Vec3
    b: Vec3
    intensity: float = 1.0
    color: Optional[Vec3] = None
    emission: Optional[str] = None
    radius: Optional[float] = None


@dataclass
class Mesh:
    """An indexed triangle mesh: ``vertices`` (N, 3), ``indices`` (M, 3) 0-based, optional
    per-vertex ``normals`` (N, 3) and ``uvs`` (N, 2, OBJ convention), and its material:
    ``albedo`` and ``specular`` (linear RGB in [0, 1]), ``shininess`` (Phong exponent),
    ``texture`` (an sRGB PNG or JPEG read with the uvs; relative paths from ``base_dir``)."""

    vertices: Any
    indices: Any
    normals: Any = None
    uvs: Any = None
    albedo: Optional[Vec3] = None
    specular: Optional[Vec3] = None
    shininess: Optional[float] = None
    texture: Optional[PathLike] = None
    smooth_angle_deg: Optional[float] = None


def _f64(a: Any, name: str) -> np.ndarray:
    try:
        return np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an array of numbers ({e})") from None


def _builder(
    camera: Camera,
    lights: Sequence[Light],
    meshes: Sequence[Mesh],
    settings: Dict[str, Any],
    base_dir: PathLike,
) -> Builder:
    b = Builder(
        tuple(camera.eye),
        tuple(camera.look_at),
        camera.width,
        camera.height,
        up=None if camera.up is None else tuple(camera.up),
        fov_deg=camera.fov_deg,
    )
    for light in lights:
        b.light(
            tuple(light.a),
            tuple(light.b),
            light.intensity,
            color=None if light.color is None else tuple(light.color),
            emission=light.emission,
            radius=light.radius,
        )
    for m in meshes:
        ind = np.asarray(m.indices)
        if ind.size and not np.issubdtype(ind.dtype, np.integer):
            raise ValueError(f"indices: dtype {ind.dtype}: expected integers")
        b.mesh(
            _f64(m.vertices, "vertices").reshape(-1, 3) if np.size(m.vertices) else np.zeros((0, 3)),
            np.ascontiguousarray(ind, dtype=np.int64).reshape(-1, 3),
            normals=None if m.normals is None else _f64(m.normals, "normals"),
            uvs=None if m.uvs is None else _f64(m.uvs, "uvs"),
            albedo=None if m.albedo is None else tuple(m.albedo),
            specular=None if m.specular is None else tuple(m.specular),
            shininess=m.shininess,
            texture=None if m.texture is None else os.fspath(m.texture),
            smooth_angle_deg=m.smooth_angle_deg,
        )
    if settings:
        b.settings(**settings)
    b.base_dir(os.fspath(base_dir))
    return b


def build(
    camera: Camera,
    lights: Sequence[Light],
    meshes: Sequence[Mesh],
    *,
    base_dir: PathLike = ".",
    **settings: Any,
) -> Scene:
    """A scene made from a camera, lights and meshes (numpy arrays), validated exactly as
    a scene file is (raises SceneError naming the table and key at fault, e.g. ``mesh 2``).
    ``settings`` are the ``[render]`` keys: shadows, samples, sampling, spp, sectors,
    bands, ambient, background."""
    return _builder(camera, lights, meshes, settings, base_dir).build()


def to_toml(
    camera: Camera,
    lights: Sequence[Light],
    meshes: Sequence[Mesh],
    *,
    base_dir: PathLike = ".",
    **settings: Any,
) -> str:
    """The TOML scene file of what :func:`build` would build (written into ``base_dir``,
    it loads as that scene)."""
    return _builder(camera, lights, meshes, settings, base_dir).to_toml()


def _progress(progress: Progress) -> Optional[Callable[[str, int, int], Any]]:
    if progress is True:

        def bar(stage: str, done: int, total: int) -> None:
            sys.stderr.write(f"\r{stage:>28} {done}/{total}")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()

        return bar
    if progress is False or progress is None:
        return None
    if not callable(progress):
        raise TypeError("progress: expected a bool or a callable(stage, done, total)")
    return progress


def render(
    scene: Scene,
    shadows: Optional[str] = None,
    samples: Optional[int] = None,
    sampling: Optional[str] = None,
    spp: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Progress = False,
    aovs: bool = False,
) -> Union[np.ndarray, Tuple[np.ndarray, Dict[str, np.ndarray]]]:
    """Renders ``scene``: the linear RGB image as a float32 array (H, W, 3), top row first.

    ``shadows`` ("analytic", "sampled" or "none"), ``samples`` and ``sampling``
    ("stratified", "regular", "random") for sampled shadows, and ``spp`` override the
    scene's ``[render]``; ``threads`` (default all cores) changes only the time.
    ``progress``: True prints the stages on stderr, a callable gets (stage, done, total).
    With ``aovs=True`` returns ``(image, passes)``: ``irradiance`` and ``visible``
    (H, W, lights), ``position``, ``normal``, ``albedo`` (H, W, 3) and ``coverage`` (H, W),
    each the mean over the pixel's samples that see a surface; the image is the same bit
    for bit either way. Ctrl-C stops the render and raises KeyboardInterrupt."""
    image, passes = _native.render(
        scene,
        shadows=shadows,
        samples=samples,
        sampling=sampling,
        spp=spp,
        threads=threads,
        progress=_progress(progress),
        aovs=aovs,
    )
    return (image, passes) if aovs else image


def probe(
    scene: Scene,
    points: Any,
    shadows: str = "analytic",
    samples: Optional[int] = None,
    sampling: Optional[str] = None,
    offset: Optional[float] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """Shadow queries at ``points`` ((N, 6): x, y, z, nx, ny, nz), as ``penumbra probe``:
    ``irradiance`` and ``visible`` (N, lights) float64, and ``intervals``, per point a
    list over lights of (K, 2) arrays of the visible light parameter (empty for sampled
    shadows). ``offset`` moves each point exactly that far along its normal (default: the
    renderer's receiver offset)."""
    pts = _f64(points, "points")
    if pts.ndim != 2:
        raise ValueError(f"points: {pts.ndim} dimensions: expected an (N, 6) array")
    return _native.probe(
        scene,
        pts,
        shadows=shadows,
        samples=samples,
        sampling=sampling,
        offset=offset,
        threads=threads,
    )


def compare(
    scene: Scene,
    samples: Optional[Sequence[int]] = None,
    sampling: Optional[Sequence[str]] = None,
    repeat: int = 1,
    reference: str = "analytic",
    threads: Optional[int] = None,
    progress: Progress = False,
) -> Dict[str, Any]:
    """``penumbra compare`` without its files: one analytic run and one sampled run per
    sample count and strategy (default 1 to 1024 samples, all three strategies), timed
    (medians of ``repeat``) and measured against ``reference`` ("analytic" or
    "sampled:N"). Returns the rows of compare.csv as a dict of columns: float64 arrays
    (NaN where the CSV is empty) and, for text columns (method, strategy, image), lists."""
    return _native.compare(
        scene,
        samples=None if samples is None else [int(n) for n in samples],
        sampling=None if sampling is None else list(sampling),
        repeat=repeat,
        reference=reference,
        threads=threads,
        progress=_progress(progress),
    )


def __getattr__(name: str) -> Any:
    # The optional parts are imported on first use: penumbra.usd needs usd-core,
    # penumbra.farm needs dask.
    if name in ("usd", "farm"):
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
