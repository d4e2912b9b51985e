"""The pictures in docs/images, each with its caption (before or after, which preset, which view).

    python -m furpipe.bench.pictures [-o docs/images] [--shared-meshes ../shared/meshes]

Writes the pictures and docs/images/README.md, whose captions carry the measured silhouette
growth of each built-in preset at the demo's default view.
"""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from ..convert.run import ConvertOptions, bundled_sample, convert
from ..fixtures.demo import DEMO
from ..preview.gl import RenderOptions
from ..preview.render import Renderer, display_transform, write_png
from .metrics import silhouette_growth

PRESETS = ("default", "short", "long", "curly", "clumped")


def _side_by_side(*images: np.ndarray) -> np.ndarray:
    return np.concatenate(images, axis=1)


def _crop(img: np.ndarray, frac: float = 0.125) -> np.ndarray:
    k = int(img.shape[0] * frac)
    return img[k:img.shape[0] - k, k:img.shape[1] - k]


def pictures(out: Path, shared_meshes: Path | None = None) -> list[tuple[str, str]]:
    """Write docs/images' pictures into `out`; (file name, caption) for each, in order."""
    out.mkdir(parents=True, exist_ok=True)
    captions = []
    skin_opts = RenderOptions(fur=False)
    with tempfile.TemporaryDirectory() as tmp:
        assets, growth = {}, {}
        for preset in PRESETS:
            rep = convert(bundled_sample(), Path(tmp) / preset,
                          ConvertOptions(name="spot", preset=preset, fallback_shells=0))
            assets[preset] = rep.asset
        r = Renderer(assets[DEMO.preset])
        before, after = DEMO.picture(r, skin_opts), DEMO.picture(r)
        write_png(out / "spot_preview.png", after)
        captions.append(("spot_preview.png",
                         f"After: what `furpipe demo` writes, spot with preset `{DEMO.preset}` at the default "
                         f"view (azimuth {DEMO.azimuth:g}, elevation {DEMO.elevation:g}), {DEMO.size}x{DEMO.size}."))
        write_png(out / "spot_before_after.png", _side_by_side(_crop(before), _crop(after)))
        captions.append(("spot_before_after.png",
                         f"Before (left): spot's bald skin alone. After (right): "
                         f"the fur, preset `{DEMO.preset}`, the demo's default view. Silhouette growth over the "
                         f"skin: {silhouette_growth(after, before):+.2f}."))
        cu = r.close_up(DEMO.azimuth, DEMO.elevation)
        near = [display_transform(r.render(cu, (480, 480), o)) for o in (skin_opts, RenderOptions())]
        write_png(out / "spot_close_up.png", _side_by_side(*near))
        captions.append(("spot_close_up.png",
                         f"Before (left) and after (right) close up, preset `{DEMO.preset}`: about three fur "
                         "tiles fill the frame, so single hairs, their Heidrich-Seidel highlights and the fins "
                         "at the silhouette show."))
        r.release()
        row = []
        for preset in PRESETS:
            rp = Renderer(assets[preset])
            full, bald = DEMO.picture(rp), DEMO.picture(rp, skin_opts)
            growth[preset] = silhouette_growth(full, bald)
            row.append(_crop(full, 0.2))
            rp.release()
        write_png(out / "spot_presets.png", _side_by_side(*row))
        rep = convert(bundled_sample(), Path(tmp) / "st", DEMO.options(fur_coords="st", fallback_shells=0))
        pair = []
        for asset in (rep.asset, assets[DEMO.preset]):
            rp = Renderer(asset)
            pair.append(np.concatenate([_crop(DEMO.picture(rp), 0.2), _crop(display_transform(rp.render(
                rp.default_camera(35.0, DEMO.elevation), (DEMO.size, DEMO.size))), 0.2)], axis=1))
            rp.release()
        write_png(out / "spot_fur_coordinates.png", np.concatenate(pair, axis=0))
        captions.append(("spot_fur_coordinates.png",
                         f"Before (top) and after (bottom), preset `{DEMO.preset}`, azimuths {DEMO.azimuth:g} and 35. Before: hairs placed over "
                         "the albedo's st (`--fur-coords st`), so density follows how the texture was unwrapped. "
                         "After: furpipe's own even fur coordinates (`primvars:fur:st`, the default)."))
        captions.append(("spot_presets.png",
                         "After, one built-in preset per panel at the demo's default view, left to right: "
                         + ", ".join(f"`{p}` ({growth[p]:+.2f} silhouette growth)" for p in PRESETS) + "."))
    fox = shared_meshes / "Fox.glb" if shared_meshes else None
    if fox is not None and fox.is_file():
        with tempfile.TemporaryDirectory() as tmp:
            # Fox.glb is about 155 units long: fur 4 units long reads at this distance
            rep = convert(fox, Path(tmp), ConvertOptions(preset=DEMO.preset, fur_length=4.0, fallback_shells=0))
            r = Renderer(rep.asset)
            start, end, _ = r.scene.time_range()
            cam = r.default_camera(azimuth=60)
            frames = []
            for tc in np.linspace(start, end, 5)[:4]:
                r.set_time(float(tc))
                frames.append(display_transform(r.render(cam, (320, 320))))
            r.release()
        write_png(out / "fox_frames.png", _side_by_side(*frames))
        captions.append(("fox_frames.png",
                         "After: Fox.glb (CC0 mesh by PixelMannen; rig and animation CC BY 4.0, @tomkranis) with "
                         f"preset `{DEMO.preset}` and 4-unit fur (the fox is about 155 long), four frames of its first animation baked to time samples; the fur "
                         "follows the skin."))
    review = _review_screenshot(out)
    if review:
        captions.append(review)
    return captions


def _review_screenshot(out: Path) -> tuple[str, str] | None:
    """The review page `furpipe demo` writes, in headless Chromium (None where there is none)."""
    from ..validate.review import write_validate_html
    from ..validate.run import validate_asset
    from .browser import Page, chromium, launch
    if chromium() is None:
        return None
    shot = (out / "validate_report.png").resolve()
    with tempfile.TemporaryDirectory() as tmp:
        here = os.getcwd()
        os.chdir(tmp)               # the page shows the asset's path as given: the demo's, not a temporary one
        try:
            convert(bundled_sample(), Path("furpipe-demo"), DEMO.options())
            report = validate_asset(Path("furpipe-demo/spot/spot.usda"), render_dir=Path("furpipe-demo/render"))
            page = Path("furpipe-demo/review.html")
            write_validate_html([report.as_dict()], page)
            with launch() as b:
                pg = Page(b, page, size=(1200, 900), viewer=False)
                pg.page.screenshot(path=str(shot))
                pg.close()
        finally:
            os.chdir(here)
    return ("validate_report.png", f"After: the top of the review page `furpipe demo` writes for spot (preset "
                                   f"`{DEMO.preset}`): key figures, findings, and the render checks' views.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m furpipe.bench.pictures", description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", type=Path, default=Path("docs/images"))
    ap.add_argument("--shared-meshes", type=Path, default=Path("../shared/meshes"))
    a = ap.parse_args(argv)
    caps = pictures(a.output, a.shared_meshes)
    lines = ["# Pictures", "", "Made by `python -m furpipe.bench.pictures -o docs/images` (the fox needs "
             "`../shared/meshes`). Before: the bald skin; after: the fur as furpipe's preview draws it.", ""]
    for name, cap in caps:
        lines += [f"![{name}]({name})", "", f"**{name}**: {cap}", ""]
    (a.output / "README.md").write_text("\n".join(lines))
    for name, cap in caps:
        print(f"{name}: {cap}")


if __name__ == "__main__":
    main()
