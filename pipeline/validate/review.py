"""One self-contained HTML review page for `validate --html` and `batch ... --html`.

Built from the same dicts as the JSON reports (AssetReport.as_dict, batch Result), so the page
and the JSON never disagree. Images are embedded as data: URIs; the only script is inline
(table sorting); colours follow prefers-color-scheme.
"""
from __future__ import annotations

import base64
import tempfile
from pathlib import Path

from .. import encode

CSS = """
:root { color-scheme: light dark; --bg:#fbfbfa; --fg:#1d1f21; --muted:#5f6368; --line:#d9d9d6;
  --ok:#1b7f3b; --bad:#b3261e; --warn:#8a5a00; --card:#ffffff; }
@media (prefers-color-scheme: dark) { :root { --bg:#16181b; --fg:#e8e8e6; --muted:#a4a7ab; --line:#34373c;
  --ok:#6fcf8e; --bad:#ff8a80; --warn:#f5c16c; --card:#1e2125; } }
* { box-sizing: border-box; }
body { margin:0; font: 16px/1.5 system-ui, -apple-system, "Segoe UI", sans-serif; background:var(--bg); color:var(--fg); }
main { max-width: 1100px; margin: 0 auto; padding: 1rem; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.3rem; margin-top: 2rem; } h3 { font-size: 1.05rem; }
section.asset { background: var(--card); border: 1px solid var(--line); border-radius: 8px; padding: 1rem; margin: 1rem 0; }
.verdict { font-weight: 700; padding: .1rem .5rem; border-radius: 4px; border: 1px solid currentColor; }
.ok { color: var(--ok); } .failed, .error { color: var(--bad); } .warning, .skipped { color: var(--warn); }
table { border-collapse: collapse; width: 100%; margin: .5rem 0; font-size: .95rem; }
th, td { border-bottom: 1px solid var(--line); padding: .35rem .5rem; text-align: left; vertical-align: top; }
td.msg { word-break: break-word; }
th button { font: inherit; font-weight: 700; background: none; border: 0; color: inherit; cursor: pointer; padding: 0; }
th button:focus-visible, a:focus-visible { outline: 2px solid var(--fg); outline-offset: 2px; }
.figs { display: grid; grid-template-columns: repeat(auto-fit, minmax(160px, 1fr)); gap: .5rem; }
.figs div { border: 1px solid var(--line); border-radius: 6px; padding: .4rem .6rem; }
.figs b { display: block; font-size: 1.1rem; }
.imgs { display: flex; flex-wrap: wrap; gap: .5rem; }
figure { margin: 0; } figcaption { font-size: .85rem; color: var(--muted); }
img { max-width: 100%; height: auto; border-radius: 4px; border: 1px solid var(--line); }
.muted { color: var(--muted); }
@media (max-width: 600px) { body { font-size: 15px; } th, td { padding: .3rem; } .hide-narrow { display: none; } }
"""

SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th button').forEach(function (btn, col) {
    btn.addEventListener('click', function () {
      var th = btn.parentElement, asc = th.getAttribute('aria-sort') !== 'ascending';
      table.querySelectorAll('th').forEach(function (h) { h.removeAttribute('aria-sort'); });
      th.setAttribute('aria-sort', asc ? 'ascending' : 'descending');
      var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = a.cells[col].getAttribute('data-v') || a.cells[col].textContent,
            y = b.cells[col].getAttribute('data-v') || b.cells[col].textContent,
            nx = parseFloat(x), ny = parseFloat(y);
        var c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""

e = encode.html


def _img(path_or_bytes, alt: str, caption: str) -> str:
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    uri = "data:image/png;base64," + base64.b64encode(data).decode()
    return f'<figure><img src="{uri}" alt="{e(alt)}"><figcaption>{e(caption)}</figcaption></figure>'


def _texture_previews(asset_root: str) -> list[str]:
    """PNG previews of the asset's fur textures: shell layers + fin texture, albedo, density."""
    import numpy as np

    from ..furtex.io import contact_sheet
    from ..preview.render import write_png
    from ..asset import fur_prims, open_asset, read_fur_textures
    out = []
    try:
        _, stage = open_asset(asset_root)
        prims = fur_prims(stage)
        if not prims:
            return out
        tex = read_fur_textures(prims[0])
    except Exception as ex:  # noqa: BLE001 - a broken asset still gets its page
        return [f'<p class="muted">Texture previews unavailable: {e(str(ex)[:200])}</p>']
    with tempfile.TemporaryDirectory() as tmp:
        sheet = Path(tmp) / "sheet.png"
        contact_sheet(tex["shells"], tex["fins"], sheet, max_layers=4)
        out.append(_img(sheet, "Fur tile: each row a shell layer (hair direction as colour, opacity, thinning); "
                               "the fin texture at the bottom", "shell layers and fin texture"))
        alb = tex["albedo"]
        from ..preview.render import display_transform
        small = alb[:: max(1, alb.shape[0] // 256), :: max(1, alb.shape[1] // 256)]
        write_png(Path(tmp) / "albedo.png", display_transform(small))
        out.append(_img(Path(tmp) / "albedo.png", "Albedo texture (display colours)", "albedo"))
        write_png(Path(tmp) / "density.png", np.repeat(small[..., 3:4], 3, -1))
        out.append(_img(Path(tmp) / "density.png", "Density (white = full fur, black = bald)", "density (albedo A)"))
    return out


def _asset_section(a: dict, anchor: str) -> str:
    ok = a.get("ok", a.get("status") in ("done", "skipped"))
    verdict = "pass" if ok else "fail"
    parts = [f'<section class="asset" id="{e(anchor)}" aria-labelledby="{e(anchor)}-h">',
             f'<h2 id="{e(anchor)}-h">{e(Path(a["asset"]).name)} '
             f'<span class="verdict {"ok" if ok else "failed"}">{verdict}</span></h2>',
             f'<p class="muted">{e(a["asset"])}</p>']
    if a.get("viewer"):
        parts.append(f'<p><a class="viewer" href="{e(encode.url(a["viewer"]))}">Open the fur in the browser viewer</a> '
                     '(WebGL2: orbit, fur length, shells, fins, level of detail)</p>')
    elif a.get("viewer_note"):
        parts.append(f'<p class="muted">No browser viewer: {e(a["viewer_note"])}</p>')
    figs = dict(a.get("figures", {}))
    figs.update({f"time: {k}": f"{v:.2f} s" for k, v in a.get("timings", {}).items()})
    if figs:
        parts.append('<h3>Key figures</h3><div class="figs">' + "".join(
            f"<div><span class='muted'>{e(str(k))}</span><b>{e(str(v))}</b></div>" for k, v in figs.items()) + "</div>")
    fs = a.get("findings", [])
    parts.append(f"<h3>Findings ({len(fs)})</h3>")
    if fs:
        parts.append('<table><thead><tr><th scope="col">rule</th><th scope="col">severity</th>'
                     '<th scope="col" class="hide-narrow">where</th><th scope="col">message</th></tr></thead><tbody>')
        for f in fs:
            parts.append(f'<tr class="finding"><td>{e(f["rule"])}</td><td class="{e(f["severity"])}">{e(f["severity"])}</td>'
                         f'<td class="hide-narrow">{e(f["site"])}</td><td class="msg">{e(f["message"])}</td></tr>')
        parts.append("</tbody></table>")
    else:
        parts.append("<p>No findings.</p>")
    imgs = [p for p in a.get("images", []) if Path(p).is_file()]
    if imgs:
        parts.append('<h3>Rendered views</h3><div class="imgs">' + "".join(
            _img(p, f"Render of {Path(a['asset']).stem}: {Path(p).stem.split('_', 1)[-1]}", Path(p).stem)
            for p in imgs) + "</div>")
    previews = _texture_previews(a["asset"]) if Path(a["asset"]).exists() else []
    if previews:
        parts.append('<h3>Fur textures</h3><div class="imgs">' + "".join(previews) + "</div>")
    parts.append("</section>")
    return "\n".join(parts)


def _page(title: str, body: str, data: dict) -> str:
    blob = encode.json_script(data, default=str)     # script content is not entity-decoded
    return (f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<title>{e(title)}</title><style>{CSS}</style></head><body><main>'
            f'<h1>{e(title)}</h1>{body}'
            f'<script type="application/json" id="report-data">{blob}</script>'
            f'<script>{SORT_JS}</script></main></body></html>\n')


def viewer_dir(page: Path, name: str) -> Path:
    """Where a review page keeps an asset's browser viewer: PAGE_web/NAME/ beside it."""
    return Path(page).with_name(Path(page).stem + "_web") / name


def viewer_names(assets: list) -> dict:
    """{asset: a folder name for its viewer}: the asset's stem, numbered where two share one."""
    names, seen = {}, {}
    for a in assets:
        stem = Path(str(a)).stem or "asset"
        seen[stem] = seen.get(stem, 0) + 1
        names[a] = stem if seen[stem] == 1 else f"{stem}_{seen[stem]}"
    return names


def write_viewers(page: Path, assets: dict) -> dict:
    """Write the browser viewer of each asset {name: asset path} beside the review page.
    Returns {name: {'viewer': href relative to the page} or {'viewer_note': why not}}."""
    import os

    from ..errors import InputError
    from ..preview.web import write_web_viewer
    links = {}
    for name, asset in assets.items():
        try:
            index = write_web_viewer(asset, viewer_dir(page, name))
            links[name] = {"viewer": Path(os.path.relpath(index.resolve(), Path(page).resolve().parent)).as_posix()}
        except InputError as ex:              # an asset the viewer cannot draw: the page says why
            links[name] = {"viewer_note": str(ex)}
    return links


def write_validate_html(report_dicts: list[dict], path: Path, viewers: dict | None = None) -> None:
    """The review page of `furpipe validate --html` (report_dicts: AssetReport.as_dict());
    viewers: {asset: write_viewers' entry} to link."""
    report_dicts = [{**a, **(viewers or {}).get(a["asset"], {})} for a in report_dicts]
    n_bad = sum(not a["ok"] for a in report_dicts)
    body = [f"<p>{len(report_dicts)} asset(s), {n_bad} failing.</p>"]
    body += [_asset_section(a, f"asset-{i}") for i, a in enumerate(report_dicts)]
    Path(path).write_text(_page("furpipe validate", "\n".join(body), {"assets": report_dicts}))


def write_batch_html(results, path: Path, out_dir: Path, viewers: dict | None = None) -> None:
    """The review page of `furpipe batch ... --html`: a sortable table, then one section per asset;
    viewers: {name: write_viewers' entry} to link."""
    from dataclasses import asdict
    rows = [asdict(r) for r in results]
    head = ('<table class="sortable"><caption class="muted">Select a column heading to sort.</caption><thead><tr>'
            + "".join(f'<th scope="col"><button type="button">{c}</button></th>'
                      for c in ("asset", "status", "findings", "seconds")) + "</tr></thead><tbody>")
    trs = []
    sections = []
    for i, r in enumerate(rows):
        anchor = f"asset-{i}"
        trs.append(f'<tr><td><a href="#{anchor}">{e(r["name"])}</a></td><td class="{e(r["status"])}">{e(r["status"])}</td>'
                   f'<td data-v="{len(r["findings"])}">{len(r["findings"])}</td><td data-v="{r["seconds"]:.3f}">'
                   f'{r["seconds"]:.2f}</td></tr>')
        asset_root = Path(out_dir) / r["name"]
        asset = str(asset_root) if asset_root.is_dir() else r["input"]
        sec = {"asset": asset, "ok": r["status"] != "failed", "findings": r["findings"],
               "timings": {"task": r["seconds"]}, "figures": {"status": r["status"]}, **(viewers or {}).get(r["name"], {})}
        if r["status"] == "failed" and r["message"] and not r["findings"]:
            sec["findings"] = [{"rule": "furpipe:Input", "severity": "error", "site": r["input"], "message": r["message"]}]
        sections.append(_asset_section(sec, anchor))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "skipped", "failed")}
    body = (f"<p>{len(rows)} asset(s): {counts['done']} done, {counts['skipped']} skipped, {counts['failed']} failed.</p>"
            + head + "".join(trs) + "</tbody></table>" + "\n".join(sections))
    Path(path).write_text(_page("furpipe batch", body, {"assets": rows}))
