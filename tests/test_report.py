"""The HTML review page, in a real headless browser (Debian's chromium driven by Playwright)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("playwright.sync_api")
from furpipe.bench import browser as chromium  # noqa: E402

pytestmark = [pytest.mark.slow,     # a real browser: seconds per page
              pytest.mark.skipif(chromium.chromium() is None, reason="no chromium here (.ci/run installs it)")]


@pytest.fixture(scope="module")
def browser():
    with chromium.launch() as b:
        yield b


def open_page(browser, path: Path, **ctx):
    """The page at the browser's usual 1280x720 (options such as viewport override it)."""
    p = chromium.Page(browser, path, (1280, 720), viewer=False, **ctx)
    return p.context, p.page, p.errors, p.remote


@pytest.fixture(scope="module")
def validate_page(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    assets = [ROOT / "samples" / "good" / "torus", ROOT / "samples" / "bad" / "wrong_fin_face",
              ROOT / "samples" / "bad" / "truncated_shells"]
    r = subprocess.run([sys.executable, "-m", "furpipe", "validate", "--render", "--render-dir", str(tmp / "views"),
                        "--html", str(tmp / "r.html"), "--json", str(tmp / "r.json"), *map(str, assets)],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr
    return tmp / "r.html", json.loads((tmp / "r.json").read_text())


def test_validate_page_offline_every_finding_every_image(browser, validate_page):
    html, data = validate_page
    context, page, errors, remote = open_page(browser, html)
    n_findings = sum(len(a["findings"]) for a in data["assets"])
    assert n_findings > 0 and page.locator("tr.finding").count() == n_findings
    for a in data["assets"]:
        for f in a["findings"]:
            assert page.get_by_text(f["message"], exact=True).count() >= 1
    widths = page.evaluate("Array.from(document.images).map(i => [i.naturalWidth, i.alt])")
    assert widths and all(w > 0 and alt for w, alt in widths)
    assert page.locator("h1").count() == 1 and page.locator("h2").count() == len(data["assets"])
    embedded = json.loads(page.locator("#report-data").text_content())
    assert embedded["assets"] == data["assets"]                   # the page and the JSON agree
    assert errors == [] and remote == []
    context.close()


def test_light_dark_and_phone(browser, validate_page):
    html, _ = validate_page
    bgs = []
    for scheme in ("light", "dark"):
        context, page, errors, _ = open_page(browser, html, color_scheme=scheme)
        bgs.append(page.evaluate("getComputedStyle(document.body).backgroundColor"))
        context.close()
    assert bgs[0] != bgs[1]
    context, page, errors, _ = open_page(browser, html, viewport={"width": 390, "height": 844}, is_mobile=True)
    assert page.evaluate("document.documentElement.scrollWidth <= window.innerWidth + 1")
    assert errors == []
    context.close()


def test_batch_page_table_sorts_and_links(browser, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    from furpipe.fixtures.shapes import torus, write_obj
    for i, n in enumerate((8, 20, 12)):
        write_obj(torus(2 * n, n), src / f"ring{i}.obj")
    (src / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    r = subprocess.run([sys.executable, "-m", "furpipe", "batch", "convert", str(src), "-o", str(tmp_path / "out"),
                        "--jobs", "2", "--html", str(tmp_path / "b.html")],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr
    context, page, errors, remote = open_page(browser, tmp_path / "b.html")
    rows = page.locator("table.sortable tbody tr")
    assert rows.count() == 4

    def column(i):
        return [rows.nth(k).locator("td").nth(i).inner_text() for k in range(rows.count())]
    page.get_by_role("button", name="seconds").click()
    secs = [float(x) for x in column(3)]
    assert secs == sorted(secs)
    page.get_by_role("button", name="seconds").click()
    assert [float(x) for x in column(3)] == sorted(secs, reverse=True)
    page.get_by_role("button", name="asset").click()
    assert column(0) == sorted(column(0))
    link = page.locator("table.sortable a").first
    target = link.get_attribute("href")
    link.click()
    assert page.locator(target).is_visible()
    assert page.get_by_text("does not", exact=False).count() or page.locator("td.failed").count() == 1
    assert errors == [] and remote == []
    context.close()
