"""Shared fixtures: the ../shared meshes (skipped cleanly where absent) and generated meshes."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("FURPIPE_SHARED", ROOT.parent / "shared")) / "meshes"
SHARED_MESHES = sorted(p.name for p in SHARED.glob("*") if p.suffix.lower() in
                       {".obj", ".ply", ".glb", ".gltf", ".stl", ".off"}) if SHARED.is_dir() else []


def shared(name: str) -> Path:
    p = SHARED / name
    if not p.is_file():
        pytest.skip(f"shared mesh {name} not available (no ../shared here)")
    return p


def grid(k: int, with_st: bool = True):
    """A k x k unit grid in z = 0: points (n, 3), faces (2k^2, 3), st == xy."""
    x, y = np.meshgrid(np.linspace(0, 1, k + 1), np.linspace(0, 1, k + 1))
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    i = np.arange(k * k)
    v = (i // k) * (k + 1) + i % k
    f = np.concatenate([np.stack([v, v + 1, v + k + 2], 1), np.stack([v, v + k + 2, v + k + 1], 1)])
    return pts, f.astype(np.int64), pts[:, :2].copy()


def uv_sphere(nu: int = 24, nv: int = 12, r: float = 1.0):
    """A closed UV sphere with a seam: points, faces, st (k, 2), st_indices (m, 3)."""
    th = np.linspace(0, np.pi, nv + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    ring = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    pts = np.concatenate([[[0, 0, 1]], ring, [[0, 0, -1]]]) * r
    top, bot = 0, len(pts) - 1
    idx = lambda i, j: 1 + i * nu + (j % nu)  # noqa: E731
    faces, sti = [], []
    # st grid with a seam column j = nu duplicated
    def sid(i, j):
        return i * (nu + 1) + j
    st = np.array([[j / nu, 1 - (i + 1) / nv] for i in range(-1, nv) for j in range(nu + 1)])
    for j in range(nu):
        faces.append([top, idx(0, j), idx(0, j + 1)]); sti.append([sid(0, j), sid(1, j), sid(1, j + 1)])
        for i in range(nv - 2):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [[a, b, c], [a, c, d]]
            A, B, C, D = sid(i + 1, j), sid(i + 2, j), sid(i + 2, j + 1), sid(i + 1, j + 1)
            sti += [[A, B, C], [A, C, D]]
        faces.append([bot, idx(nv - 2, j + 1), idx(nv - 2, j)])
        sti.append([sid(nv, j), sid(nv - 1, j + 1), sid(nv - 1, j)])
    return pts.astype(np.float64), np.array(faces, np.int64), st.astype(np.float64), np.array(sti, np.int64)


# Hypothesis: the default profile searches properly; CI (CI=true) runs a short, deterministic one.
try:
    from hypothesis import HealthCheck, settings

    settings.register_profile("default", max_examples=100, deadline=None)
    settings.register_profile("ci", max_examples=20, deadline=None, derandomize=True,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default"))
except ImportError:  # pragma: no cover
    pass


def have_gl() -> bool:
    """A headless OpenGL 3.3 context can be made here (Mesa's EGL, or a GPU's)."""
    try:
        from furpipe.preview.render import headless_context
        headless_context().release()
        return True
    except Exception:  # noqa: BLE001
        return False


requires_gl = pytest.mark.skipif(not have_gl(), reason="no headless OpenGL (EGL) here")


@pytest.fixture(scope="module")
def gl_context():
    from furpipe.preview.render import headless_context
    c = headless_context()
    yield c
    c.release()


@pytest.fixture
def ctx(gl_context):
    """The module's GL context, made current (a CLI run in this process made its own current, and
    vertex arrays are not shared between contexts) and checked for errors before and after each
    test (as moderngl's own tests do)."""
    with gl_context:
        assert gl_context.error == "GL_NO_ERROR"
        yield gl_context
        assert gl_context.error == "GL_NO_ERROR"


def breathing_torus(path: Path) -> Path:
    """A USD torus whose points breathe over 12 time codes (24 per second); returns the layer."""
    from pxr import Sdf, Usd, UsdGeom, Vt

    from furpipe.fixtures.shapes import torus
    t = torus(24, 12)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Z")
    stage.SetTimeCodesPerSecond(24)
    root = UsdGeom.Xform.Define(stage, "/Breath")
    stage.SetDefaultPrim(root.GetPrim())
    mesh = UsdGeom.Mesh.Define(stage, "/Breath/torus")
    mesh.CreateFaceVertexCountsAttr([3] * t.n_faces)
    mesh.CreateFaceVertexIndicesAttr(t.faces.reshape(-1).tolist())
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    pv.Set(Vt.Vec2fArray.FromNumpy(t.st.astype(np.float32)))
    pv.SetIndices(Vt.IntArray.FromNumpy(t.st_indices.reshape(-1).astype(np.int32)))
    for f in range(12):
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy((t.points * (1 + 0.2 * np.sin(f / 2))).astype(np.float32)), f)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(11)
    stage.Save()
    return path


def furpipe_cli(*args, cwd=None, env=None, timeout=None):
    """furpipe's command line run in-process by typer's runner, answering like subprocess.run
    (returncode, stdout, stderr): no interpreter start per call. An exception the CLI lets
    escape is written to stderr as the traceback a process would print, so tests that look for
    one still see it. Tests that need a real process (killing it, a window) start one."""
    import subprocess
    import traceback

    from typer.testing import CliRunner

    from furpipe.cli import app
    here = os.getcwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        r = CliRunner().invoke(app, [str(a) for a in args], env=env, catch_exceptions=True)
    finally:
        os.chdir(here)
    stderr = r.stderr
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        stderr += "Traceback (most recent call last):\n" + "".join(traceback.format_exception(r.exception))
    return subprocess.CompletedProcess(list(args), r.exit_code, r.stdout, stderr)
