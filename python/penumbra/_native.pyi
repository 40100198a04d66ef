"""Type stubs of the native extension `penumbra._native` (python/src/lib.rs)."""

from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

Vec3 = Tuple[float, float, float]

PASS_NAMES: List[str]

class PenumbraError(Exception):
    """An error of the penumbra library; `file`, `line`, `column` where it has a place."""

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    context: Optional[str]

class SceneError(PenumbraError):
    """A scene (file or built in code) was refused."""

class Scene:
    """A validated scene."""

    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def lights(self) -> int: ...
    @property
    def triangles(self) -> int: ...
    @property
    def shadows(self) -> str: ...

class Builder:
    """A scene made in code, validated by `build` as a scene file is."""

    def __init__(
        self,
        eye: Vec3,
        look_at: Vec3,
        width: int,
        height: int,
        up: Optional[Vec3] = None,
        fov_deg: Optional[float] = None,
    ) -> None: ...
    def light(
        self,
        a: Vec3,
        b: Vec3,
        intensity: float = 1.0,
        color: Optional[Vec3] = None,
        emission: Optional[str] = None,
        radius: Optional[float] = None,
    ) -> None: ...
    def mesh(
        self,
        vertices: np.ndarray,
        indices: np.ndarray,
        normals: Optional[np.ndarray] = None,
        uvs: Optional[np.ndarray] = None,
        albedo: Optional[Vec3] = None,
        specular: Optional[Vec3] = None,
        shininess: Optional[float] = None,
        texture: Optional[str] = None,
        smooth_angle_deg: Optional[float] = None,
    ) -> None: ...
    def settings(
        self,
        shadows: Optional[str] = None,
        samples: Optional[int] = None,
        sampling: Optional[str] = None,
        spp: Optional[int] = None,
        sectors: Optional[int] = None,
        bands: Optional[int] = None,
        ambient: Optional[Vec3] = None,
        background: Optional[Vec3] = None,
    ) -> None: ...
    def base_dir(self, path: str) -> None: ...
    def to_toml(self) -> str: ...
    def build(self) -> Scene: ...

def load(path: str) -> Scene: ...
def render(
    scene: Scene,
    shadows: Optional[str] = None,
    samples: Optional[int] = None,
    sampling: Optional[str] = None,
    spp: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[str, int, int], Any]] = None,
    aovs: bool = False,
) -> Tuple[np.ndarray, Optional[Dict[str, np.ndarray]]]: ...
def probe(
    scene: Scene,
    points: np.ndarray,
    shadows: str = "analytic",
    samples: Optional[int] = None,
    sampling: Optional[str] = None,
    offset: Optional[float] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...
def compare(
    scene: Scene,
    samples: Optional[List[int]] = None,
    sampling: Optional[List[str]] = None,
    repeat: int = 1,
    reference: str = "analytic",
    threads: Optional[int] = None,
    progress: Optional[Callable[[str, int, int], Any]] = None,
) -> Dict[str, Any]: ...
