"""USD stages as penumbra scenes, read with Pixar's usd-core (``pip install usd-core``).

    scene = penumbra.usd.load("shot.usda", frame=12)
    image = penumbra.render(scene)

What is read (docs/usd.md states the mapping in full):

- ``UsdGeomMesh``: points, faceVertexCounts/Indices (polygons fanned into triangles,
  ``orientation = "leftHanded"`` reversed), normals (``normals`` or ``primvars:normals``)
  and ``primvars:st`` of any interpolation, world transform at the frame baked in;
  the material: a bound ``UsdPreviewSurface`` (diffuseColor, a value or a ``UsdUVTexture``
  file; specularColor with ``useSpecularWorkflow = 1``, else metallic; roughness) or, with
  none, ``primvars:displayColor``.
- ``UsdGeomCamera``: its world transform, focalLength and the apertures (the field of view).
- ``UsdLuxCylinderLight``: a tube light along its local X axis (length, radius, color,
  intensity x 2^exposure, normalize, treatAsLine).
- The stage's ``metersPerUnit`` and ``upAxis``: the scene is in metres with +z up.

Other lights and prims of other types are left out with one warning each
(:class:`UsdWarning`), named by prim path. ``python -m penumbra.usd STAGE -o OUT.toml``
(or the ``penumbra-usd2toml`` script) writes the scene as a TOML scene file.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

import penumbra

__all__ = ["UsdWarning", "describe", "load", "to_toml", "main", "shininess_of_roughness"]

# Types that hold or describe other prims, or are read through the prims that use them:
# no warning.
_QUIET = {"", "Xform", "Scope", "Material", "Shader", "NodeGraph", "GeomSubset"}


class UsdWarning(UserWarning):
    """A part of the stage penumbra does not render (named by prim path)."""


def _pxr():
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "penumbra.usd needs Pixar's usd-core: pip install usd-core"
        ) from e
    return Usd, UsdGeom, UsdLux, UsdShade, Sdf


def shininess_of_roughness(roughness: float) -> float:
    """The Phong exponent of a UsdPreviewSurface roughness r: with alpha = r^2 (the GGX
    width), the Beckmann-Phong equivalence m = 2 / alpha^2 - 2, clamped to [0, 10000]."""
    a2 = float(roughness) ** 4
    if a2 <= 2.0 / 10002.0:
        return 10000.0
    return min(10000.0, max(0.0, 2.0 / a2 - 2.0))


def _warn(seen: set, path: str, message: str) -> None:
    if path in seen:
        return
    seen.add(path)
    warnings.warn(f"{path}: {message}", UsdWarning, stacklevel=3)


def _stage_frame(stage, up_axis: str, mpu: float) -> np.ndarray:
    """The 4x4 matrix (row-vector convention, as USD's) from stage units and axes to
    penumbra's: metres, +z up (a Y-up stage is turned +90 degrees about X)."""
    c = np.eye(4) * mpu
    c[3, 3] = 1.0
    if up_axis == "Y":
        rot = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
        c = c @ rot
    return c


def _points(p: np.ndarray, m: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3] + m[3, :3]


def _input_value(shader, name: str, time):
    """A UsdShade input's value, or (source shader, output name) when connected."""
    inp = shader.GetInput(name)
    if not inp:
        return None
    if inp.HasConnectedSource():
        src = inp.GetConnectedSource()
        if src:
            return ("connected", src[0], src[1])
    v = inp.Get(time)
    return v


def _material(prim, time, seen, UsdShade) -> Dict[str, Any]:
    """albedo, specular, shininess and texture (with its primvar) of the bound material."""
    out: Dict[str, Any] = {}
    path = str(prim.GetPath())
    mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if mat:
        surf = mat.ComputeSurfaceSource()
        shader = surf[0] if surf else None
        sid = shader.GetIdAttr().Get() if shader else None
        if shader and sid == "UsdPreviewSurface":
            diffuse = _input_value(shader, "diffuseColor", time)
            if diffuse is None:
                diffuse = (0.18, 0.18, 0.18)
            if isinstance(diffuse, tuple) and diffuse and diffuse[0] == "connected":
                tex = UsdShade.Shader(diffuse[1].GetPrim())
                if tex.GetIdAttr().Get() == "UsdUVTexture":
                    f = tex.GetInput("file")
                    asset = f.Get(time) if f else None
                    if asset is not None and asset.path:
                        file = asset.resolvedPath or asset.path
                        if not os.path.isabs(file):
                            layer = prim.GetStage().GetRootLayer().realPath
                            file = os.path.join(os.path.dirname(layer), file)
                        out["texture"] = file
                        out["st"] = _st_name(tex, time, UsdShade)
                        cs = tex.GetInput("sourceColorSpace")
                        if cs and cs.Get(time) == "raw":
                            _warn(seen, path, "texture with sourceColorSpace raw is read as sRGB")
                    fb = tex.GetInput("fallback")
                    fbv = fb.Get(time) if fb else None
                    diffuse = tuple(fbv)[:3] if fbv is not None else (0.18, 0.18, 0.18)
                else:
                    _warn(seen, path, f"diffuseColor from a {tex.GetIdAttr().Get()} shader is not read; using 0.18")
                    diffuse = (0.18, 0.18, 0.18)
            diffuse = np.array(tuple(diffuse), dtype=np.float64)
            flag = _input_value(shader, "useSpecularWorkflow", time)
            rough = _input_value(shader, "roughness", time)
            rough = 0.5 if rough is None or isinstance(rough, tuple) else float(rough)
            if flag == 1:
                spec = _input_value(shader, "specularColor", time)
                if spec is None or isinstance(spec, tuple):
                    # Unset (USD's default is black) or connected (not read).
                    spec = np.zeros(3)
                spec = np.array(tuple(spec), dtype=np.float64)
                albedo = diffuse
            else:
                metal = _input_value(shader, "metallic", time)
                metal = 0.0 if metal is None or isinstance(metal, tuple) else float(metal)
                spec = 0.04 * (1.0 - metal) + diffuse * metal
                albedo = diffuse * (1.0 - metal)
            out["albedo"] = tuple(float(x) for x in np.clip(albedo, 0.0, 1.0))
            if np.any(spec > 0):
                out["specular"] = tuple(float(x) for x in np.clip(spec, 0.0, 1.0))
                out["shininess"] = shininess_of_roughness(rough)
            return out
        if shader:
            _warn(seen, path, f"material {mat.GetPath()}: shader {sid} is not a UsdPreviewSurface; using displayColor")
    return out


def _st_name(tex, time, UsdShade) -> str:
    """The primvar a UsdUVTexture reads (its st input's UsdPrimvarReader_float2 varname)."""
    st = tex.GetInput("st")
    if st and st.HasConnectedSource():
        src = st.GetConnectedSource()
        reader = UsdShade.Shader(src[0].GetPrim())
        v = reader.GetInput("varname")
        name = v.Get(time) if v else None
        if name:
            return str(name)
    return "st"


def _corner_values(primvar, time, counts, indices, npoints, what, seen, path):
    """A primvar's values at each face corner (faceVarying order), or None."""
    if not primvar or not primvar.HasValue():
        return None
    vals = primvar.ComputeFlattened(time)
    if vals is None:
        return None
    vals = np.asarray(vals, dtype=np.float64)
    interp = primvar.GetInterpolation()
    ncorners = int(np.sum(counts))
    if interp in ("vertex", "varying") and len(vals) == npoints:
        return vals[indices]
    if interp == "faceVarying" and len(vals) == ncorners:
        return vals
    if interp == "uniform" and len(vals) == len(counts):
        return np.repeat(vals, counts, axis=0)
    if interp == "constant" and len(vals) >= 1:
        return np.repeat(vals[:1], ncorners, axis=0)
    _warn(seen, path, f"{what}: {len(vals)} values for interpolation {interp}; ignored")
    return None


def _mesh(prim, time, xf, conv, seen, UsdGeom, UsdShade) -> Optional[penumbra.Mesh]:
    path = str(prim.GetPath())
    mesh = UsdGeom.Mesh(prim)
    pts = mesh.GetPointsAttr().Get(time)
    counts = mesh.GetFaceVertexCountsAttr().Get(time)
    idx = mesh.GetFaceVertexIndicesAttr().Get(time)
    if pts is None or counts is None or idx is None or len(pts) == 0:
        _warn(seen, path, "mesh without points or faces; left out")
        return None
    pts = np.asarray(pts, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.int64)
    idx = np.asarray(idx, dtype=np.int64)
    if counts.sum() != len(idx) or (len(idx) and (idx.min() < 0 or idx.max() >= len(pts))):
        _warn(seen, path, "faceVertexCounts and faceVertexIndices disagree with the points; left out")
        return None
    world = np.array(xf.GetLocalToWorldTransform(prim), dtype=np.float64) @ conv
    left = mesh.GetOrientationAttr().Get(time) == "leftHanded"
    # A mirroring transform turns the winding too.
    flip = left != (np.linalg.det(world[:3, :3]) < 0)
    # Fan triangulation over face corners: (first, k, k + 1).
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    per_face = np.maximum(counts - 2, 0)
    if per_face.sum() == 0:
        _warn(seen, path, "mesh without a face of three or more corners; left out")
        return None
    face = np.repeat(np.arange(len(counts)), per_face)
    k = np.arange(len(face)) - np.repeat(np.cumsum(per_face) - per_face, per_face) + 1
    first = starts[face]
    if flip:
        tri = np.stack([first, first + k + 1, first + k], axis=1)
    else:
        tri = np.stack([first, first + k, first + k + 1], axis=1)
    # Each face corner is a vertex of its own (the loader welds equal positions back), so
    # normals and st of any interpolation keep their values.
    corner_pos = _points(pts[idx], world)
    primvars = UsdGeom.PrimvarsAPI(prim)
    normals = None
    pn = primvars.GetPrimvar("normals")
    if pn and pn.HasValue():
        normals = _corner_values(pn, time, counts, idx, len(pts), "primvars:normals", seen, path)
    else:
        na = mesh.GetNormalsAttr()
        nv = na.Get(time) if na else None
        if nv is not None and len(nv):
            nv = np.asarray(nv, dtype=np.float64)
            interp = mesh.GetNormalsInterpolation()
            if interp in ("vertex", "varying") and len(nv) == len(pts):
                normals = nv[idx]
            elif interp == "faceVarying" and len(nv) == len(idx):
                normals = nv
            elif interp == "uniform" and len(nv) == len(counts):
                normals = np.repeat(nv, counts, axis=0)
            else:
                _warn(seen, path, f"normals: {len(nv)} values for interpolation {interp}; ignored")
    if normals is not None:
        # Authored normals are vectors as given, whatever the orientation (which decides
        # only the winding); penumbra turns shading normals to the viewer's side itself.
        normals = normals @ np.linalg.inv(world[:3, :3]).T
    mat = _material(prim, time, seen, UsdShade)
    uvs = None
    if "texture" in mat:
        uvs = _corner_values(primvars.GetPrimvar(mat.pop("st")), time, counts, idx, len(pts), "st", seen, path)
        if uvs is None:
            _warn(seen, path, "textured material but no st primvar; the texture is left out")
            mat.pop("texture")
        else:
            uvs = uvs[:, :2]
    else:
        mat.pop("st", None)
    if "albedo" not in mat:
        dc = primvars.GetPrimvar("displayColor")
        if dc and dc.HasValue():
            vals = np.asarray(dc.ComputeFlattened(time), dtype=np.float64)
            if len(vals):
                if len(vals) > 1 and not np.all(vals == vals[0]):
                    _warn(seen, path, "displayColor varies over the mesh; its mean is used")
                mat["albedo"] = tuple(float(x) for x in np.clip(vals.mean(axis=0), 0, 1))
    return penumbra.Mesh(
        vertices=corner_pos,
        indices=tri,
        normals=normals,
        uvs=uvs,
        albedo=mat.get("albedo"),
        specular=mat.get("specular"),
        shininess=mat.get("shininess"),
        texture=mat.get("texture"),
    )


def _camera(prim, time, xf, conv, width, height, seen, UsdGeom) -> penumbra.Camera:
    cam = UsdGeom.Camera(prim)
    path = str(prim.GetPath())
    if cam.GetProjectionAttr().Get(time) == "orthographic":
        _warn(seen, path, "orthographic projection is rendered as perspective")
    f = float(cam.GetFocalLengthAttr().Get(time))
    va = float(cam.GetVerticalApertureAttr().Get(time))
    ha = float(cam.GetHorizontalApertureAttr().Get(time))
    m = np.array(xf.GetLocalToWorldTransform(prim), dtype=np.float64) @ conv
    eye = m[3, :3]
    fwd = np.array([0.0, 0.0, -1.0]) @ m[:3, :3]
    up = np.array([0.0, 1.0, 0.0]) @ m[:3, :3]
    fwd = fwd / np.linalg.norm(fwd)
    up = up / np.linalg.norm(up)
    if width is None:
        width = 640
    if height is None:
        height = max(1, int(round(width * va / ha)))
    fov = math.degrees(2.0 * math.atan(va / (2.0 * f)))
    return penumbra.Camera(
        eye=tuple(map(float, eye)),
        look_at=tuple(map(float, eye + fwd)),
        up=tuple(map(float, up)),
        fov_deg=fov,
        width=int(width),
        height=int(height),
    )


def _cylinder(prim, time, xf, conv, UsdLux) -> penumbra.Light:
    light = UsdLux.CylinderLight(prim)

    def get(attr, default):
        v = attr.Get(time) if attr else None
        return default if v is None else v

    length = float(get(light.GetLengthAttr(), 1.0))
    radius = float(get(light.GetRadiusAttr(), 0.5))
    color = tuple(float(c) for c in get(light.GetColorAttr(), (1.0, 1.0, 1.0)))
    le = float(get(light.GetIntensityAttr(), 1.0)) * 2.0 ** float(get(light.GetExposureAttr(), 0.0))
    m = np.array(xf.GetLocalToWorldTransform(prim), dtype=np.float64) @ conv
    a, b = _points(np.array([[-length / 2, 0, 0], [length / 2, 0, 0]]), m)
    # The radius in metres: the transform's scale across the axis.
    r = radius * float(np.linalg.norm(np.array([0.0, 1.0, 0.0]) @ m[:3, :3]))
    if bool(get(light.GetNormalizeAttr(), False)):
        area = 2.0 * math.pi * r * float(np.linalg.norm(b - a))
        le = le / area if area > 0 else 0.0
    # A thin Lambertian cylinder of radius r and radiance Le: I0 = 2 r Le (tube emission).
    line = bool(get(light.GetTreatAsLineAttr(), False))
    return penumbra.Light(
        a=tuple(map(float, a)),
        b=tuple(map(float, b)),
        intensity=2.0 * r * le,
        color=color,
        emission="tube",
        radius=0.0 if line else r,
    )


def describe(
    path: str,
    frame: Optional[float] = None,
    camera: Optional[str] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
) -> Tuple[penumbra.Camera, List[penumbra.Light], List[penumbra.Mesh]]:
    """The camera, lights and meshes of the stage at ``path`` at time ``frame`` (default:
    the stage's start time code when it has a time range, else the default time):
    what :func:`load` builds. ``camera``: a camera prim path (default the first camera);
    ``width`` x ``height``: the image size (default 640 wide, the height from the
    apertures' ratio)."""
    Usd, UsdGeom, UsdLux, UsdShade, _ = _pxr()
    stage = Usd.Stage.Open(os.fspath(path))
    if stage is None:
        raise penumbra.PenumbraError(f"{path}: cannot open the USD stage")
    if frame is not None:
        time = Usd.TimeCode(float(frame))
    elif stage.HasAuthoredTimeCodeRange():
        time = Usd.TimeCode(stage.GetStartTimeCode())
    else:
        time = Usd.TimeCode.Default()
    conv = _stage_frame(stage, UsdGeom.GetStageUpAxis(stage), UsdGeom.GetStageMetersPerUnit(stage))
    xf = UsdGeom.XformCache(time)
    seen: set = set()
    lights: List[penumbra.Light] = []
    meshes: List[penumbra.Mesh] = []
    cams = []
    for prim in stage.Traverse():
        p = str(prim.GetPath())
        if prim.IsA(UsdGeom.Imageable):
            if UsdGeom.Imageable(prim).ComputeVisibility(time) == UsdGeom.Tokens.invisible:
                continue
        t = str(prim.GetTypeName())
        if prim.IsA(UsdGeom.Mesh):
            m = _mesh(prim, time, xf, conv, seen, UsdGeom, UsdShade)
            if m is not None:
                meshes.append(m)
        elif prim.IsA(UsdGeom.Camera):
            cams.append(prim)
        elif prim.IsA(UsdLux.CylinderLight):
            lights.append(_cylinder(prim, time, xf, conv, UsdLux))
        elif prim.HasAPI(UsdLux.LightAPI):
            _warn(seen, p, f"{t} is not a linear light: left out (penumbra renders UsdLuxCylinderLight)")
        elif t not in _QUIET:
            _warn(seen, p, f"prim type {t} is not supported: left out")
    if camera is not None:
        chosen = stage.GetPrimAtPath(camera)
        if not chosen or not chosen.IsA(UsdGeom.Camera):
            raise penumbra.PenumbraError(f"{path}: {camera} is not a UsdGeomCamera: expected a camera prim path")
    elif cams:
        chosen = cams[0]
        for other in cams[1:]:
            _warn(seen, str(other.GetPath()), f"a second camera: {chosen.GetPath()} is used")
    else:
        raise penumbra.PenumbraError(f"{path}: no UsdGeomCamera: expected a camera to render from")
    cam = _camera(chosen, time, xf, conv, width, height, seen, UsdGeom)
    return cam, lights, meshes


def load(
    path: str,
    frame: Optional[float] = None,
    camera: Optional[str] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    **settings: Any,
) -> penumbra.Scene:
    """The USD stage at ``path`` at ``frame`` as a penumbra scene (see :func:`describe`);
    ``settings`` are the ``[render]`` keys of :func:`penumbra.build`."""
    cam, lights, meshes = describe(path, frame, camera, width, height)
    return penumbra.build(cam, lights, meshes, **settings)


def to_toml(
    path: str,
    out: str,
    frame: Optional[float] = None,
    camera: Optional[str] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    **settings: Any,
) -> str:
    """The TOML scene file of the stage (written by :func:`main`); texture paths are made
    relative to the folder of ``out``, where the file is to be written."""
    cam, lights, meshes = describe(path, frame, camera, width, height)
    base = os.path.dirname(os.path.abspath(out))
    for m in meshes:
        if m.texture is not None:
            m.texture = os.path.relpath(os.path.abspath(m.texture), base)
    return penumbra.to_toml(cam, lights, meshes, base_dir=base, **settings)


def sequence(
    path: str,
    out_dir: str,
    frames: Optional[Sequence[float]] = None,
    camera: Optional[str] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    **settings: Any,
) -> List[str]:
    """A USD stage's frame range as a sequence of TOML scene files, one a frame, for
    :func:`penumbra.farm.render` or ``penumbra farm-template``: ``out_dir/STEM.NNNN.toml``
    (the frame's time code, rounded, four digits), written whole, each at its frame (see
    :func:`to_toml`). ``frames`` default: every whole time code from the stage's start to
    its end. Returns the paths in frame order."""
    if frames is None:
        Usd = _pxr()[0]
        stage = Usd.Stage.Open(str(path))
        if stage is None:
            raise penumbra.PenumbraError(f"{path}: cannot open the USD stage: expected a readable stage")
        lo, hi = stage.GetStartTimeCode(), stage.GetEndTimeCode()
        frames = [float(f) for f in range(int(math.floor(lo)), int(math.floor(hi)) + 1)]
    os.makedirs(out_dir, exist_ok=True)
    stem = os.path.splitext(os.path.basename(str(path)))[0]
    names = [f"{stem}.{int(round(f)):04d}.toml" for f in frames]
    if len(set(names)) != len(names):
        raise ValueError(f"frames={list(frames)!r}: expected time codes that round to distinct whole frames")
    paths = []
    for f, name in zip(frames, names):
        out = os.path.join(out_dir, name)
        text = to_toml(str(path), out, f, camera, width, height, **settings)
        tmp = out + ".tmp"
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, out)
        paths.append(out)
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``penumbra-usd2toml STAGE -o OUT.toml [--frame F] [--camera PATH] [--width W]
    [--height H]``: the stage as a TOML scene file."""
    ap = argparse.ArgumentParser(
        prog="penumbra-usd2toml",
        description="Write a USD stage (meshes, UsdGeomCamera, UsdLuxCylinderLight) as a penumbra TOML scene file.",
    )
    ap.add_argument("stage", help="the USD stage (.usda, .usdc, .usd)")
    ap.add_argument("-o", "--output", required=True, help="the TOML scene file to write")
    ap.add_argument("--frame", type=float, help="time code (default: the stage's start)")
    ap.add_argument("--camera", help="camera prim path (default: the first camera)")
    ap.add_argument("--width", type=int, help="image width (default 640)")
    ap.add_argument("--height", type=int, help="image height (default: from the apertures)")
    a = ap.parse_args(argv)
    try:
        text = to_toml(a.stage, a.output, a.frame, a.camera, a.width, a.height)
        # Validated as penumbra render will read it.
        tmp = a.output + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        try:
            penumbra.load(tmp)
        except penumbra.PenumbraError:
            os.remove(tmp)
            raise
        os.replace(tmp, a.output)
    except (penumbra.PenumbraError, OSError) as e:
        print(f"penumbra-usd2toml: {e}", file=sys.stderr)
        return 2
    print(f"wrote {a.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
