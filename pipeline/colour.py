"""Colour: albedo to scene-linear with OpenColorIO; density into alpha.

The albedo is read with OpenImageIO and converted by OCIO from its colour space (by default
sRGB for 8/16-bit images, linear Rec.709 for float images such as EXR) to the scene-linear
space (ACEScg by default). The config is `$OCIO` if set, else OCIO's built-in CG config.
OIIO's own colorconvert is not used: it bundles its own OCIO and unpremultiplies by default.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

BUILTIN_CONFIG = "cg-config-latest"
ALIASES = {  # friendly names -> colour spaces of the built-in CG config
    "srgb": "sRGB - Texture", "linear": "Linear Rec.709 (sRGB)", "lin_rec709": "Linear Rec.709 (sRGB)",
    "acescg": "ACEScg", "raw": "Raw",
}


@dataclass(frozen=True)
class Albedo:
    """rgba (H, W, 4) float32, picture order: scene-linear RGB and density in A."""

    rgba: np.ndarray
    colour_space: str
    source: str


def config():
    import PyOpenColorIO as OCIO
    env = os.environ.get("OCIO")
    try:
        return OCIO.Config.CreateFromFile(env) if env else OCIO.Config.CreateFromBuiltinConfig(BUILTIN_CONFIG)
    except OCIO.Exception as e:
        raise InputError(env, f"cannot load the OCIO config ({e})") from None


def resolve_space(cfg, name: str) -> str:
    """A colour space name of `cfg` from a name, an alias or a role."""
    n = ALIASES.get(name.lower(), name)
    cs = cfg.getColorSpace(n)
    if cs is None:
        raise InputError(None, f"unknown colour space '{name}' in the OCIO config "
                               f"(try one of: {', '.join(list(cfg.getColorSpaceNames())[:12])}, ...)")
    return cs.getName()


def convert(rgb: np.ndarray, src: str, dst: str) -> np.ndarray:
    """(..., 3) float32 from colour space src to dst with OCIO's CPU processor."""
    import PyOpenColorIO as OCIO
    cfg = config()
    s, d = resolve_space(cfg, src), resolve_space(cfg, dst)
    out = np.ascontiguousarray(rgb, np.float32).copy()
    if s == d:
        return out
    proc = cfg.getProcessor(s, d).getDefaultCPUProcessor()
    flat = out.reshape(-1, 3)
    proc.apply(OCIO.PackedImageDesc(flat, flat.shape[0], 1, 3))
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


def _read(path: Path) -> tuple[np.ndarray, str]:
    """Pixels (H, W, C) float32 and the file's format name; alpha left unassociated."""
    import OpenImageIO as oiio
    cfg = oiio.ImageSpec()
    cfg.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), cfg)
    if inp is None:
        from .errors import oiio_error
        raise InputError(path, f"cannot read the image ({oiio_error('unknown format')})")
    try:
        spec = inp.spec()
        from .limits import Limits
        limit = Limits.from_env().max_image_pixels
        if spec.width * spec.height > limit:
            raise InputError(path, f"image of {spec.width}x{spec.height} is over the limit of {limit:,} pixels "
                                   "(FURPIPE_MAX_IMAGE_PIXELS)")
        px = inp.read_image(oiio.FLOAT)
        if px is None:
            from .errors import oiio_error
            raise InputError(path, f"cannot read the pixels ({oiio_error()})")
        fmt = str(spec.format)
    finally:
        inp.close()
    px = np.asarray(px, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return px, fmt


def load_albedo(path: str | Path | None, data: bytes | None = None, colour_space: str | None = None,
                target: str = "acescg", density_map: str | Path | None = None,
                constant: tuple[float, float, float] = (0.5, 0.4, 0.3)) -> Albedo:
    """The albedo as scene-linear RGB with density in A.

    path / data : an image file, or its bytes (embedded glTF textures); neither: `constant`
        (given in sRGB display values 0..1) on a 4x4 image.
    colour_space : the input's space; default sRGB for integer images, linear for float ones.
    density_map : a greyscale image resized (nearest) to the albedo; its first channel becomes A.
    """
    src_name = str(path) if path else ("embedded" if data else "constant")
    if data is not None and path is None:
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "embedded.img"
            f.write_bytes(data)
            px, fmt = _read(f)
    elif path is not None:
        px, fmt = _read(Path(path))
    else:
        c = np.asarray(constant, np.float32)
        if c.shape != (3,) or not np.isfinite(c).all() or (c < 0).any() or (c > 1).any():
            raise InputError(None, f"--fur-color needs three numbers in 0..1, got {constant}")
        px, fmt = np.broadcast_to(c, (4, 4, 3)).copy(), "uint8"
    if not np.isfinite(px).all():
        raise InputError(src_name, "the albedo has NaN or Inf pixels")
    rgb = px[..., :3] if px.shape[-1] >= 3 else np.repeat(px[..., :1], 3, -1)
    space = colour_space or ("linear" if fmt in ("half", "float", "double") else "srgb")
    rgb = convert(rgb, space, target)
    rgb = np.clip(rgb, 0.0, None)      # gamut mapping can dip below 0; albedo cannot
    dens = np.ones(rgb.shape[:2], np.float32)
    if density_map is not None:
        d, _ = _read(Path(density_map))
        if not np.isfinite(d).all():
            raise InputError(density_map, "the density map has NaN or Inf pixels")
        # both at the finer of the two resolutions (nearest), so neither loses its edges
        H, W = max(rgb.shape[0], d.shape[0]), max(rgb.shape[1], d.shape[1])
        rgb = _nearest(rgb, H, W)
        dens = np.clip(_nearest(d, H, W)[..., 0], 0.0, 1.0)
    rgba = np.concatenate([rgb, dens[..., None]], -1).astype(np.float32)
    return Albedo(rgba, resolve_space(config(), target), src_name)


def _nearest(img: np.ndarray, H: int, W: int) -> np.ndarray:
    rr = np.arange(H) * img.shape[0] // H
    cc = np.arange(W) * img.shape[1] // W
    return img[rr][:, cc]


def write_albedo(path: Path, albedo: Albedo) -> None:
    """RGBA half EXR (A = density, unassociated: it is not coverage)."""
    import OpenImageIO as oiio
    H, W, _ = albedo.rgba.shape
    spec = oiio.ImageSpec(W, H, 4, oiio.HALF)
    spec.channelnames = ("R", "G", "B", "A")
    spec.attribute("compression", "zip")
    spec.attribute("DateTime", "")      # OIIO stamps the time unless told not to: same input, same bytes
    spec.attribute("oiio:ColorSpace", albedo.colour_space)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec) or not out.write_image(albedo.rgba):
        raise OSError(f"{path}: cannot write ({oiio.geterror()})")
    out.close()
