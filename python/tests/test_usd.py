"""USD stages written here with usd-core: a room lit by two cylinder lights, with a
textured mesh, a camera and a time-sampled transform, render equal, bit for bit, to the
same scene written by hand as a TOML scene file (every number of the stage is dyadic, so
the unit and axis conversion and the transforms are exact on both sides). Also: the
conversion to TOML, the warnings, the frame."""

import math
import struct
import subprocess
import sys
import warnings
import zlib

import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt  # noqa: E402

import penumbra  # noqa: E402
import penumbra.usd  # noqa: E402

W, H = 48, 36
FOCAL, VAP, HAP = 50.0, 24.0, 32.0
MPU = 0.5  # stage units are half-metres; the stage is Y-up


def write_png(path, rgb):
    """An 8-bit RGB PNG of the (h, w, 3) uint8 array."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    path.write_bytes(png + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


# Local geometry, in stage units (Y up).
FLOOR = [(-6, 0, -6), (6, 0, -6), (6, 0, 6), (-6, 0, 6)]
BACK = [(-4, 0.5, -4), (4, 0.5, -4), (4, 4.5, -4), (-4, 4.5, -4)]
BACK_ST = [(0, 0), (1, 0), (1, 1), (0, 1)]
BOX = [(x, y, z) for y in (0, 1) for z in (-0.5, 0.5) for x in (-0.5, 0.5)]
BOX_FACES = [
    (0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3),
]
BOX_AT = {1.0: (-2.0, 0.0, 0.0), 3.0: (2.0, 0.0, 0.0)}
LIGHTS = [  # translate, length, radius, intensity, exposure, colour
    ((0.0, 3.5, -1.0), 4.0, 0.125, 8.0, 1.0, (1.0, 0.75, 0.5)),
    ((1.0, 3.0, 2.0), 2.0, 0.0625, 16.0, 0.0, (0.5, 0.75, 1.0)),
]
CAM_AT = (0.0, 2.0, 10.0)
ROUGH = 0.5


def write_stage(path, extra=False):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, MPU)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    UsdGeom.Xform.Define(stage, "/World")

    floor = UsdGeom.Mesh.Define(stage, "/World/floor")
    floor.CreatePointsAttr([Gf.Vec3f(*p) for p in FLOOR])
    floor.CreateFaceVertexCountsAttr([4])
    floor.CreateFaceVertexIndicesAttr([0, 3, 2, 1])  # facing +Y
    mat = UsdShade.Material.Define(stage, "/World/mats/floor")
    sh = UsdShade.Shader.Define(stage, "/World/mats/floor/pbr")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.5, 0.5))
    sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(ROUGH)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(floor.GetPrim()).Bind(mat)

    back = UsdGeom.Mesh.Define(stage, "/World/back")
    back.CreatePointsAttr([Gf.Vec3f(*p) for p in BACK])
    back.CreateFaceVertexCountsAttr([4])
    back.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    st = UsdGeom.PrimvarsAPI(back).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
    )
    st.Set([Gf.Vec2f(*t) for t in BACK_ST])
    mat = UsdShade.Material.Define(stage, "/World/mats/poster")
    sh = UsdShade.Shader.Define(stage, "/World/mats/poster/pbr")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    sh.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    reader = UsdShade.Shader.Define(stage, "/World/mats/poster/st")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex = UsdShade.Shader.Define(stage, "/World/mats/poster/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("poster.png")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.ConnectableAPI(), "result"
    )
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.ConnectableAPI(), "rgb"
    )
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(back.GetPrim()).Bind(mat)

    box = UsdGeom.Mesh.Define(stage, "/World/box")
    box.CreatePointsAttr([Gf.Vec3f(*p) for p in BOX])
    box.CreateFaceVertexCountsAttr([4] * 6)
    box.CreateFaceVertexIndicesAttr([i for f in BOX_FACES for i in f])
    box.CreateDisplayColorAttr([Gf.Vec3f(0.75, 0.25, 0.125)])
    op = box.AddTranslateOp()
    for t, v in BOX_AT.items():
        op.Set(Gf.Vec3d(*v), t)

    for k, (at, length, radius, inten, expo, color) in enumerate(LIGHTS):
        lt = UsdLux.CylinderLight.Define(stage, f"/World/tube{k}")
        lt.CreateLengthAttr(length)
        lt.CreateRadiusAttr(radius)
        lt.CreateIntensityAttr(inten)
        lt.CreateExposureAttr(expo)
        lt.CreateColorAttr(Gf.Vec3f(*color))
        lt.AddTranslateOp().Set(Gf.Vec3d(*at))

    cam = UsdGeom.Camera.Define(stage, "/World/cam")
    cam.CreateFocalLengthAttr(FOCAL)
    cam.CreateVerticalApertureAttr(VAP)
    cam.CreateHorizontalApertureAttr(HAP)
    cam.AddTranslateOp().Set(Gf.Vec3d(*CAM_AT))
    if extra:
        UsdLux.SphereLight.Define(stage, "/World/bulb")
        UsdGeom.Sphere.Define(stage, "/World/ball")
        UsdGeom.Camera.Define(stage, "/World/cam2")
    stage.GetRootLayer().Save()
    return path


def z_up(p):
    """Stage (Y-up, half-metre) point to penumbra's (Z-up, metres): exact for these values."""
    x, y, z = p
    return [x * MPU, -z * MPU, y * MPU]


def toml_scene(tmp_path, frame):
    """The same scene written by hand: the local geometry with a TOML transform (scale,
    +90 degrees about x, translate), each light and the camera from the documented mapping."""
    f = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
    fov = math.degrees(2 * math.atan(VAP / (2 * FOCAL)))
    t = (frame - 1) / 2
    box_at = [a + (b - a) * t for a, b in zip(BOX_AT[1.0], BOX_AT[3.0])]
    place = lambda tr: f"transform = {{ scale = {MPU}, rotate_deg = [90, 0, 0], translate = {f(z_up(tr))} }}"  # noqa: E731
    eye = z_up(CAM_AT)
    s = f"[camera]\neye = {f(eye)}\nlook_at = {f([eye[0], eye[1] + 1, eye[2]])}\nup = [0, 0, 1]\n"
    s += f"fov_deg = {fov!r}\nwidth = {W}\nheight = {H}\n"
    for at, length, radius, inten, expo, color in LIGHTS:
        c = z_up(at)
        half = length / 2 * MPU
        r = radius * MPU
        s += f"[[light]]\na = {f([c[0] - half, c[1], c[2]])}\nb = {f([c[0] + half, c[1], c[2]])}\n"
        s += f"intensity = {2 * r * inten * 2 ** expo!r}\ncolor = {f(color)}\nemission = \"tube\"\nradius = {r!r}\n"
    shin = 2 / (ROUGH**2) ** 2 - 2
    s += f"[[mesh]]\nvertices = [{', '.join(f(p) for p in FLOOR)}]\nindices = [[0, 3, 2], [0, 2, 1]]\n"
    s += f"{place((0, 0, 0))}\nmaterial = {{ albedo = [0.5, 0.5, 0.5], specular = [0.04, 0.04, 0.04], shininess = {shin!r} }}\n"
    s += f"[[mesh]]\nvertices = [{', '.join(f(p) for p in BACK)}]\nindices = [[0, 1, 2], [0, 2, 3]]\n"
    s += f"uvs = [{', '.join(f(u) for u in BACK_ST)}]\n{place((0, 0, 0))}\n"
    s += "material = { albedo = [0.18, 0.18, 0.18], texture = \"poster.png\" }\n"
    tris = [t for q in BOX_FACES for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    s += f"[[mesh]]\nvertices = [{', '.join(f(p) for p in BOX)}]\nindices = {[list(t) for t in tris]}\n"
    s += f"{place(box_at)}\nmaterial = {{ albedo = [0.75, 0.25, 0.125] }}\n"
    out = tmp_path / f"room-{frame}.toml"
    out.write_text(s)
    return out


@pytest.fixture
def room(tmp_path):
    rng = np.random.default_rng(7)
    write_png(tmp_path / "poster.png", rng.integers(0, 256, (8, 8, 3), dtype=np.uint8))
    return write_stage(tmp_path / "room.usda")


def test_a_stage_renders_as_the_same_scene_written_as_toml(room, tmp_path):
    for frame in (1.0, 2.0):
        scene = penumbra.usd.load(room, frame=frame, width=W)
        assert (scene.width, scene.height, scene.lights) == (W, H, 2)
        img = penumbra.render(scene)
        want = penumbra.render(penumbra.load(toml_scene(tmp_path, frame)))
        assert img.max() > 0.05
        assert np.array_equal(img, want), np.abs(img - want).max()
    # The time-sampled transform moves the box between frames.
    a = penumbra.render(penumbra.usd.load(room, frame=1, width=W))
    b = penumbra.render(penumbra.usd.load(room, frame=3, width=W))
    assert not np.array_equal(a, b)
    # Without a frame: the stage's start time code.
    assert np.array_equal(penumbra.render(penumbra.usd.load(room, width=W)), a)


def test_usd2toml_writes_a_scene_file_that_renders_the_same(room, tmp_path):
    out = tmp_path / "sub" / "room.toml"
    out.parent.mkdir()
    r = subprocess.run(
        [sys.executable, "-m", "penumbra.usd", str(room), "-o", str(out), "--frame", "2", "--width", str(W)],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    assert 'texture = "../poster.png"' in out.read_text()
    img = penumbra.render(penumbra.load(out))
    assert np.array_equal(img, penumbra.render(penumbra.usd.load(room, frame=2, width=W)))
    r = subprocess.run(
        [sys.executable, "-m", "penumbra.usd", str(tmp_path / "none.usda"), "-o", str(out)],
        capture_output=True, text=True,
    )
    assert r.returncode != 0


def test_a_frame_range_is_a_sequence_of_scene_files(room, tmp_path):
    # The stage's whole time codes (its range is 1 to 3), one scene file a frame, each the
    # stage at its frame; the box moves, so the frames differ.
    paths = penumbra.usd.sequence(room, str(tmp_path / "seq"), width=W)
    assert [p.rsplit("/", 1)[1] for p in paths] == ["room.0001.toml", "room.0002.toml", "room.0003.toml"]
    imgs = [penumbra.render(penumbra.load(p)) for p in paths]
    for f, img in zip((1, 2, 3), imgs):
        assert np.array_equal(img, penumbra.render(penumbra.usd.load(room, frame=f, width=W)))
    assert not np.array_equal(imgs[0], imgs[2])
    # Chosen frames; two that round to the same frame number are refused.
    assert len(penumbra.usd.sequence(room, str(tmp_path / "two"), frames=[1, 3], width=W)) == 2
    with pytest.raises(ValueError):
        penumbra.usd.sequence(room, str(tmp_path / "bad"), frames=[1.0, 1.2], width=W)


def test_unsupported_prims_warn_once_each_by_path(tmp_path):
    write_png(tmp_path / "poster.png", np.zeros((2, 2, 3), dtype=np.uint8))
    stage = write_stage(tmp_path / "extra.usda", extra=True)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        scene = penumbra.usd.load(stage, frame=1, width=W)
    msgs = sorted(str(x.message) for x in w if issubclass(x.category, penumbra.usd.UsdWarning))
    assert len(msgs) == 3, msgs
    assert msgs[0].startswith("/World/ball: prim type Sphere is not supported")
    assert msgs[1].startswith("/World/bulb: SphereLight is not a linear light")
    assert msgs[2].startswith("/World/cam2: a second camera: /World/cam is used")
    assert scene.lights == 2


def test_the_mapping_of_materials_and_lights():
    assert penumbra.usd.shininess_of_roughness(1.0) == 0.0
    assert penumbra.usd.shininess_of_roughness(0.5) == 30.0
    assert penumbra.usd.shininess_of_roughness(0.0) == 10000.0


def test_a_stage_without_camera_is_refused(tmp_path):
    stage = Usd.Stage.CreateNew(str(tmp_path / "nocam.usda"))
    UsdLux.CylinderLight.Define(stage, "/l")
    stage.GetRootLayer().Save()
    with pytest.raises(penumbra.PenumbraError, match="no UsdGeomCamera"):
        penumbra.usd.load(tmp_path / "nocam.usda")


def test_lights_normals_and_winding_follow_the_transform(tmp_path):
    stage = Usd.Stage.CreateNew(str(tmp_path / "t.usda"))  # Z-up, metres
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    lt = UsdLux.CylinderLight.Define(stage, "/l")
    lt.CreateLengthAttr(2.0)
    lt.CreateRadiusAttr(0.25)
    lt.CreateIntensityAttr(4.0)
    lt.CreateExposureAttr(-1.0)
    lt.CreateNormalizeAttr(True)
    lt.CreateTreatAsLineAttr(True)
    lt.AddTranslateOp().Set(Gf.Vec3d(0, 0, 3))
    lt.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    m = UsdGeom.Mesh.Define(stage, "/m")
    m.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(1, 1, 0), Gf.Vec3f(0, 1, 0)])
    m.CreateFaceVertexCountsAttr([4])
    m.CreateFaceVertexIndicesAttr([0, 3, 2, 1])
    m.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    m.CreateNormalsAttr([Gf.Vec3f(0, 0, 1)] * 4)
    m.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    m.AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))  # mirrored
    cam = UsdGeom.Camera.Define(stage, "/c")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 10))
    stage.GetRootLayer().Save()
    camera, lights, meshes = penumbra.usd.describe(str(tmp_path / "t.usda"), width=32)
    (light,) = lights
    assert light.a == (-2.0, 0.0, 3.0) and light.b == (2.0, 0.0, 3.0)
    # Le = 4 x 2^-1 over the side area 2 pi r L (r = 0.5, L = 4), I0 = 2 r Le; no lamp.
    assert math.isclose(light.intensity, 2 * 0.5 * 2.0 / (2 * math.pi * 0.5 * 4.0))
    assert light.radius == 0.0 and light.emission == "tube"
    (mesh,) = meshes
    # The left-handed face mirrored: wound counter-clockwise seen from +z again.
    p = mesh.vertices[mesh.indices[0]]
    assert np.cross(p[1] - p[0], p[2] - p[0])[2] > 0
    # Authored normals as given (the mirror in x leaves +z alone).
    assert np.allclose(mesh.normals / np.linalg.norm(mesh.normals, axis=1)[:, None], [0, 0, 1])
    # The camera looks down -z from (0, 0, 10): its default apertures give the height.
    assert camera.eye == (0.0, 0.0, 10.0) and camera.look_at == (0.0, 0.0, 9.0)
    assert camera.height == round(32 * 15.2908 / 20.955)


def test_polygons_are_fanned_from_their_first_corner(tmp_path):
    stage = Usd.Stage.CreateNew(str(tmp_path / "p.usda"))
    m = UsdGeom.Mesh.Define(stage, "/m")
    ring = [Gf.Vec3f(math.cos(a), math.sin(a), 0) for a in np.linspace(0, 2 * math.pi, 6)[:5]]
    m.CreatePointsAttr([Gf.Vec3f(0, 0, 1), Gf.Vec3f(1, 0, 1), Gf.Vec3f(0, 1, 1)] + ring)
    m.CreateFaceVertexCountsAttr([3, 5, 2])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 4, 5, 6, 7, 0, 1])
    UsdGeom.Camera.Define(stage, "/c").AddTranslateOp().Set(Gf.Vec3d(0, 0, 10))
    stage.GetRootLayer().Save()
    _, _, (mesh,) = penumbra.usd.describe(str(tmp_path / "p.usda"))
    # Face corners are vertices of their own: 3 + 5 + 2; the two-corner face gives none.
    assert len(mesh.vertices) == 10
    assert mesh.indices.tolist() == [[0, 1, 2], [3, 4, 5], [3, 5, 6], [3, 6, 7]]
