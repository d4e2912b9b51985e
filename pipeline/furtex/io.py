"""Writing the fur textures through OpenImageIO: shells.exr (one part per layer), fins.exr
(furpipe.asset reads them).

EXR sorts channel names, so channels are always looked up by name. Values are written as half
floats: thinning then has about 2048 steps near 1, finer than any density map it is compared to.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .raster import FIN_CHANNELS, SHELL_CHANNELS


def _spec(w: int, h: int, channels, name: str | None, fmt):
    import OpenImageIO as oiio
    spec = oiio.ImageSpec(w, h, len(channels), fmt)
    spec.channelnames = tuple(channels)
    spec.attribute("compression", "zip")
    spec.attribute("DateTime", "")      # OIIO stamps the time unless told not to: same input, same bytes
    if name:
        spec.attribute("name", name)
    return spec


def write_shells(path: Path, layers: np.ndarray, half: bool = True) -> None:
    """Write (L, H, W, 8) shell layers as a multi-part EXR, part k named shell.KK."""
    import OpenImageIO as oiio
    fmt = oiio.HALF if half else oiio.FLOAT
    L, H, W, C = layers.shape
    specs = [_spec(W, H, SHELL_CHANNELS, f"shell.{k:02d}", fmt) for k in range(L)]
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), specs):
        raise OSError(f"{path}: cannot write ({oiio.geterror()})")
    try:
        for k in range(L):
            if k and not out.open(str(path), specs[k], "AppendSubimage"):
                raise OSError(f"{path}: cannot append part {k} ({out.geterror()})")
            if not out.write_image(np.ascontiguousarray(layers[k], np.float32)):
                raise OSError(f"{path}: cannot write part {k} ({out.geterror()})")
    finally:
        out.close()


def write_fins(path: Path, fins: np.ndarray, half: bool = True) -> None:
    """Write the (H, W, 7) fin texture as a single-part EXR."""
    import OpenImageIO as oiio
    H, W, _ = fins.shape
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), _spec(W, H, FIN_CHANNELS, None, oiio.HALF if half else oiio.FLOAT)):
        raise OSError(f"{path}: cannot write ({oiio.geterror()})")
    try:
        if not out.write_image(np.ascontiguousarray(fins, np.float32)):
            raise OSError(f"{path}: cannot write ({out.geterror()})")
    finally:
        out.close()


def contact_sheet(layers: np.ndarray, fins: np.ndarray, path: Path, max_layers: int = 8) -> None:
    """A PNG a person reads: per shown layer, direction as colour, opacity, thinning; then the fin.

    Rows: one per shown layer (evenly chosen when there are more than `max_layers`), three
    tiles each; the fin texture's three tiles at the bottom, scaled to the tile width.
    """
    import OpenImageIO as oiio
    L, R, _, _ = layers.shape
    show = np.unique(np.linspace(0, L - 1, min(L, max_layers)).round().astype(int))
    ci = {c: i for i, c in enumerate(SHELL_CHANNELS)}

    def tiles(img, chans):
        d = img[..., [chans["dir.x"], chans["dir.y"], chans["dir.z"]]] * 0.5 + 0.5
        op = np.repeat(img[..., chans["opacity"], None], 3, -1)
        th = np.repeat(img[..., chans["thinning"], None], 3, -1) * (img[..., chans["coverage"], None] > 0)
        return np.concatenate([d, op, th], axis=1)

    rows = [tiles(layers[k], ci) for k in show]
    fci = {c: i for i, c in enumerate(FIN_CHANNELS)}
    H, W, _ = fins.shape
    # nearest-neighbour resample of the fin to the tile width, keeping its aspect
    fh = max(1, int(round(H * R / W)))
    rr = (np.arange(fh) * H // fh)
    cc = (np.arange(R) * W // R)
    f = fins[rr][:, cc]
    rows.append(np.zeros((2, 3 * R, 3)))
    rows.append(tiles(f, fci))
    sheet = np.clip(np.concatenate(rows, axis=0), 0, 1)
    img = (sheet * 255 + 0.5).astype(np.uint8)
    spec = oiio.ImageSpec(img.shape[1], img.shape[0], 3, oiio.UINT8)
    spec.attribute("DateTime", "")
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(), img)
    if not buf.write(str(path)):
        raise OSError(f"{path}: cannot write ({buf.geterror()})")
