"""Render checks for `furpipe validate --render`: draw views, turn what is wrong into findings."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

RENDER_RULES = {
    "furpipe:RenderShaders": "The shell, fin and skin programs compile and link on this OpenGL.",
    "furpipe:RenderGLError": "Drawing the asset raises no OpenGL error.",
    "furpipe:RenderFinite": "The float framebuffer holds no NaN or Inf.",
    "furpipe:RenderFurBeyondSkin": "Fur reaches beyond the bald skin's silhouette.",
    "furpipe:RenderFinsAtSilhouette": "Fins add coverage at silhouettes.",
    "furpipe:RenderBrightness": "The rendered fur is neither black nor blown out.",
}
VIEWS = (35.0, 155.0, 275.0)     # azimuths, degrees


def render_checks(asset, out_dir: Path | None, size=(256, 256)):
    """Findings (rule, severity, site, message) and the written image paths."""
    from ..preview.gl import RenderOptions
    from ..preview.render import BACKGROUND, Renderer, contact_sheet, display_transform, over_background, write_png
    from .findings import Finding
    findings, written = [], []
    try:
        r = Renderer(asset)
    except Exception as e:  # noqa: BLE001 - any failure to build the programs is a finding
        msg = " ".join(str(e).split())[:600]
        rule = "furpipe:RenderShaders" if "GLSL" in msg or "compile" in msg.lower() or "link" in msg.lower() \
            else "furpipe:RenderGLError"
        return [Finding(rule, "error", str(asset), msg)], written
    name = r.root.stem
    views, beyond, fin_gain, lum = [], [], [], []
    nonfinite = 0
    opts = RenderOptions()
    for az in VIEWS:
        cam = r.default_camera(azimuth=az)
        full = r.render(cam, size, opts, background=None)
        skin = r.render(cam, size, replace(opts, fur=False), background=None)
        nofin = r.render(cam, size, replace(opts, fins=False), background=None)
        nonfinite += int((~np.isfinite(full)).sum())
        outside = skin[..., 3] < 0.5
        beyond.append(float((full[..., 3][outside] > 0.02).mean()) if outside.any() else 0.0)
        fin_gain.append(float(np.clip(full[..., 3] - nofin[..., 3], 0, None)[outside].sum()))
        fur_px = full[..., 3] > 0.5
        disp = display_transform(np.nan_to_num(full))
        if fur_px.any():
            lum.append(float((disp[fur_px] @ np.array([0.2126, 0.7152, 0.0722])).mean()))
        views.append(display_transform(over_background(np.nan_to_num(full), BACKGROUND)))
    # a close-up where a few fur tiles fill the frame: where fur defects show
    close = r.render(r.close_up(VIEWS[0]), size, opts, background=None)
    nonfinite += int((~np.isfinite(close)).sum())
    closeup = display_transform(over_background(np.nan_to_num(close), BACKGROUND))
    comb = None
    if r.has_comb():               # the groom, where the asset has one: lines over the skin
        cam = r.default_camera(azimuth=VIEWS[0])
        comb = r.comb_overlay(cam, size)
    err = r.gl_error()
    r.release()
    site = str(r.root)
    if err != "GL_NO_ERROR":
        findings.append(Finding("furpipe:RenderGLError", "error", site, f"OpenGL reported {err}"))
    if nonfinite:
        findings.append(Finding("furpipe:RenderFinite", "error", site, f"{nonfinite} framebuffer values are NaN or Inf"))
    if max(beyond) <= 0.0:
        findings.append(Finding("furpipe:RenderFurBeyondSkin", "error", site,
                                "no fur pixel reaches beyond the skin's silhouette in any view "
                                "(fur:length zero, textures empty, or density 0 everywhere?)"))
    if max(fin_gain) <= 0.0:
        findings.append(Finding("furpipe:RenderFinsAtSilhouette", "warning", site,
                                "fins add nothing at the silhouettes of any view"))
    if lum and not 0.02 <= float(np.mean(lum)) <= 0.97:
        findings.append(Finding("furpipe:RenderBrightness", "warning", site,
                                f"mean display luminance of the fur is {np.mean(lum):.3f} (expected 0.02..0.97)"))
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        for az, v in zip(VIEWS, views):
            p = out_dir / f"{name}_view{int(az):03d}.png"
            write_png(p, v)
            written.append(p)
        p = out_dir / f"{name}_closeup.png"
        write_png(p, closeup)
        written.append(p)
        if comb is not None:
            p = out_dir / f"{name}_comb.png"
            write_png(p, comb)
            written.append(p)
        p = out_dir / f"{name}_contact.png"
        write_png(p, contact_sheet(views + [closeup], len(views) + 1))
        written.append(p)
    return findings, written
