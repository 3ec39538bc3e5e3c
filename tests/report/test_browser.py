"""Every page of the report loads in headless Chromium (installed from Debian when missing)
from a file:// URL, without network, without any console error, exception or failed load;
figures are decoded and the 3D view draws and animates (one page of every kind by default,
every page in `make bench`). A deliberately broken page proves
that the check fails when it should.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.report.chromium import Browser, PageError, drawn, ensure_chromium, file_url
from tests.report.conftest import EVIL


@pytest.fixture(scope="module")
def browser():
    with Browser(ensure_chromium()) as b:
        yield b


IMAGES_READY = (
    "Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)"
    " && document.images.length"
)


def _show_frame(browser: Browser, k: str) -> None:
    browser.evaluate(
        "Plotly.animate('view3d', ["
        + repr(k)
        + "], {mode: 'immediate', frame: {duration: 0, redraw: true}, transition: {duration: 0}})"
    )


# One page of every kind the site has (a chromium page load with Plotly takes 5-15 s on 2
# cores, so the default suite loads these; `make bench` loads every page): the index, a
# torque-driven optimum, a muscle-driven one with and one without activation dynamics, an
# OpenSim model's, a simulation, the muscle examples, each kind of comparison, and the page
# whose scenario strings hold HTML.
ONE_OF_EACH_KIND = (
    "index.html",
    "reach.html",
    "arm_lift.html",
    "arm_lift_activation_dynamics.html",
    "arm26_reach.html",
    "pendulum3.html",
    "e1a.html",
    "e2a.html",
    "compare-finger_grasp.html",
    "compare-e1a.html",
    "compare-arm_lift.html",
    "evil.html",
)


def test_one_page_of_each_kind_loads_and_draws(
    browser, report_site, example_results, activation_dynamics_result
):
    check_pages(browser, report_site, example_results, activation_dynamics_result,
                ONE_OF_EACH_KIND)  # fmt: skip


@pytest.mark.slow
def test_every_page_loads_and_draws(
    browser, report_site, example_results, activation_dynamics_result
):
    check_pages(browser, report_site, example_results, activation_dynamics_result, None)


def check_pages(browser, report_site, example_results, activation_dynamics_result, chosen):
    """Load each page of ``chosen`` (None: every page), which must all exist: no console
    error, exception, failed load or dialog; figures decoded; the 3D view draws, has its
    traces and frames, and animates."""
    site, paths, _ = report_site
    pages = sorted(p.name for p in site.directory.glob("*.html"))
    chosen = pages if chosen is None else chosen
    assert set(chosen) <= set(pages)
    # index, one per result, comparisons of finger_grasp (criteria), e1a (integrators) and
    # arm_lift (with and without activation dynamics)
    assert len(pages) == len(paths) + 4
    excitation_page = f"{activation_dynamics_result.stem}.html"
    assert "excitations.png" in (site.directory / excitation_page).read_text()
    assert "compare-arm_lift.html" in pages
    examples = {f"{stem}.html" for stem in example_results} | {"compare-e1a.html"}
    assert examples <= set(pages)
    dialogs = []
    for name in chosen:
        page = site.directory / name
        browser.load(file_url(page))
        html = page.read_text()
        n_figures = html.count('<figure class="plot"')
        if name in examples:
            assert n_figures >= 2 and 'id="view3d"' not in html, name
        if n_figures:
            browser.wait_for(IMAGES_READY)
            assert browser.evaluate("document.images.length") == n_figures
            if name in examples:  # decoded at their full size, not broken placeholders
                widths = browser.evaluate("Array.from(document.images).map(i => i.naturalWidth)")
                assert min(widths) >= 500, (name, widths)
        if 'id="view3d"' in html:
            browser.wait_for("document.body.dataset.view3d === 'drawn'")
            n_traces = browser.evaluate("document.getElementById('view3d').data.length")
            assert n_traces >= 3, name
            assert browser.evaluate("document.querySelector('#view3d canvas') !== null")
            first = browser.screenshot("#view3d")
            assert drawn(first), f"{name}: the 3D view is blank"
            n_frames = browser.evaluate("document.getElementById('view3d')._transitionData"
                                        "._frames.length")  # fmt: skip
            assert n_frames >= 5, name
            _show_frame(browser, str(n_frames - 1))
            last = browser.screenshot("#view3d")
            assert first.shape != last.shape or not np.array_equal(first, last), (
                f"{name}: the last frame looks like the first"
            )
        browser.assert_no_errors(name)
        dialogs += [
            ev for ev in browser.events if ev.get("method") == "Page.javascriptDialogOpening"
        ]
    assert dialogs == [], "a user string ran as script"


def test_the_check_fails_on_a_broken_page(browser, tmp_path):
    cases = {
        "console.html": "<script>console.error('deliberate')</script>",
        "throws.html": "<script>undefined_function()</script>",
        "missing.html": '<script src="no-such-file.js"></script><img src="no-such.png">',
    }
    for name, body in cases.items():
        page = tmp_path / name
        page.write_text(
            f"<!DOCTYPE html><html><head><title>x</title></head><body>{body}</body></html>"
        )
        browser.load(file_url(page))
        with pytest.raises(PageError, match=re.escape(name)):
            browser.assert_no_errors(name)
    ok = tmp_path / "ok.html"
    ok.write_text(
        "<!DOCTYPE html><html><head><link rel='icon' href='data:,'><title>ok</title></head>"
        "<body><p>fine</p></body></html>"
    )
    browser.load(file_url(ok))
    browser.assert_no_errors("ok.html")


def test_user_strings_are_escaped(report_site):
    site, _, _ = report_site
    pages = {p.name: p.read_text() for p in site.directory.glob("*.html")}
    assert not any(EVIL in text for text in pages.values())
    assert not any("<b>bold</b>" in text for text in pages.values())
    evil_page = pages["evil.html"]
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in evil_page  # name, description, text
    assert "&amp; &lt;b&gt;bold&lt;/b&gt;" in evil_page
    assert "evil&lt;script&gt;" in pages["index.html"]
