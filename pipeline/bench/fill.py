"""Measures and baselines for hole filling, used only by the benchmarks and their tests: the mip
chain's direction error, and OpenImageIO's push-pull fill to compare furpipe's against."""
from __future__ import annotations

import numpy as np

from ..params import TOL


def mip_direction_error(raw: np.ndarray, mips: list[np.ndarray], channels: tuple[str, ...]) -> list[dict]:
    """Angle between each mip texel's direction and its footprint's reference direction.

    The reference is the opacity-weighted mean direction of the covered level-0 pixels in the
    texel's footprint (from the unfilled data); texels whose footprint holds no covered pixel
    are not judged. Returns, per level, the mean, p95 and max angle in degrees.
    """
    ci = {c: i for i, c in enumerate(channels)}
    di = [ci["dir.x"], ci["dir.y"], ci["dir.z"]]
    w = (raw[..., ci["opacity"]] * (raw[..., ci["coverage"]] > 0))[..., None]
    ref_num = raw[..., di] * w
    out = []
    for lvl, m in enumerate(mips):
        f = 2 ** lvl
        H, W = m.shape[-3], m.shape[-2]
        r = ref_num[..., : H * f, : W * f, :]
        r = r.reshape(*r.shape[:-3], H, f, W, f, 3).sum(axis=(-4, -2))
        rn = np.linalg.norm(r, axis=-1)
        judged = rn > 1e-12
        d = m[..., di]
        dn = np.linalg.norm(d, axis=-1)
        cosang = np.einsum("...k,...k->...", r, d) / np.maximum(rn * dn, 1e-30)
        ang = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))[judged]
        if ang.size == 0:
            out.append(dict(level=lvl, mean=0.0, p95=0.0, max=0.0))
        else:
            out.append(dict(level=lvl, mean=float(ang.mean()), p95=float(np.percentile(ang, 95)),
                            max=float(ang.max())))
    return out


def fill_pushpull(img: np.ndarray, channels: tuple[str, ...]) -> np.ndarray:
    """The same fill by OpenImageIO's ImageBufAlgo.fillholes_pushpull, for comparison.

    Coverage is the alpha; each layer is filled on its own. Directions renormalized as ours.
    """
    import OpenImageIO as oiio
    ci = {c: i for i, c in enumerate(channels)}
    lead = img.shape[:-3]
    H, W, C = img.shape[-3:]
    a = img.reshape(-1, H, W, C)
    fill_ch = [i for c, i in ci.items() if c not in ("opacity", "coverage")]
    out = a.copy()
    for li in range(a.shape[0]):  # per layer: OIIO fills one image at a time
        m = (a[li, ..., ci["coverage"]] > 0).astype(np.float32)
        rgba = np.concatenate([a[li][..., fill_ch] * m[..., None], m[..., None]], -1)
        spec = oiio.ImageSpec(W, H, len(fill_ch) + 1, oiio.FLOAT)
        spec.alpha_channel = len(fill_ch)
        buf = oiio.ImageBuf(spec)
        buf.set_pixels(oiio.ROI(), np.ascontiguousarray(rgba))
        res = oiio.ImageBufAlgo.fillholes_pushpull(buf)
        px = res.get_pixels(oiio.FLOAT)[..., : len(fill_ch)]
        out[li][..., fill_ch] = np.where(m[..., None] > 0, a[li][..., fill_ch], px)
    d = out[..., [ci["dir.x"], ci["dir.y"], ci["dir.z"]]]
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    good = n > TOL.tiny
    out[..., [ci["dir.x"], ci["dir.y"], ci["dir.z"]]] = np.where(good, d / np.where(good, n, 1), [0, 0, 1])
    return out.reshape(*lead, H, W, C)
