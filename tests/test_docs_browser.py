"""The documentation site in a real browser with no network: headless Chromium loads the index, a
theory page, the API reference and a notebook page from the files, as a reader offline would.
MathJax, served by the site itself (docs/build.py copies Debian's libjs-mathjax), must have
typeset every formula: as many MathJax outputs as the page has math elements, no TeX error, no
raw TeX left in the visible text; its web fonts load from the site; every internal link and image
of those pages resolves to a file of the site (and an anchor to an id there). Screenshots go to
pytest's temporary folder (their path is printed).

The site is the session's build without the notebooks executed (conftest.py), or the folder
FUNDAMENTAL_DOCS_SITE names (.ci/run: the site with the notebooks' outputs). Without Chromium
the tests skip saying so; .ci/run installs it (and libjs-mathjax) so that CI runs them.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

CHROMIUM = next(filter(None, map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium; "
                                                         ".ci/run installs it)")
#: no network at all: every host name fails to resolve and the proxy is a closed port
OFFLINE = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-extensions", "--proxy-server=127.0.0.1:9",
           "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=20000"]
PAGES = ["index.html", "theory/manifold.html", "api.html", "notebooks/09_humanoid_controllability.html",
         "notebooks/01_symbolic_core.html"]  # 01: with its outputs (.ci/run), canonical forms in LaTeX
#: TeX a reader should never see: MathJax's delimiters, an environment, a $-delimited formula
RAW_TEX = re.compile(r"\\\(|\\\)|\\\[|\\\]|\\begin\{|\$\$|\$[^$\s][^$\n]*\$")


@pytest.fixture(scope="module")
def site(request, tmp_path_factory) -> Path:
    """A copy of the site (the probes below add pages to it; the original is left as built)."""
    given = os.environ.get("FUNDAMENTAL_DOCS_SITE")
    if given:
        built = Path(given)
    else:
        built, r = request.getfixturevalue("docs_site")
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    copy = tmp_path_factory.mktemp("site") / "html"
    shutil.copytree(built, copy)
    return copy


def _chromium(*args: str) -> str:
    r = subprocess.run([CHROMIUM, *OFFLINE, *args], capture_output=True, text=True, timeout=180,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def dom(page: Path) -> str:
    """The page's DOM after its scripts ran (MathJax included), offline."""
    return _chromium("--dump-dom", page.as_uri())


class Page(HTMLParser):
    """What the checks read from an HTML text: its links and images, ids, math elements, the
    classes of its elements, and its visible text (no script, style, pre or code)."""

    HIDDEN = {"script", "style", "pre", "code", "head", "title"}

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.urls, self.ids, self.classes, self.text, self.math, self.tex = [], set(), [], [], 0, 0
        self._hidden = 0
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.urls += [a[k] for k in ("href", "src") if a.get(k) and tag in ("a", "img", "link", "script", "source")]
        self.ids.update(v for k, v in attrs if k in ("id", "name") and v)
        classes = (a.get("class") or "").split()
        self.classes += classes
        self.math += tag in ("span", "div") and "math" in classes
        self.tex += tag == "script" and (a.get("type") or "").startswith("math/tex")
        self._hidden += tag in self.HIDDEN

    def handle_endtag(self, tag):
        self._hidden -= tag in self.HIDDEN and self._hidden > 0

    def handle_data(self, data):
        if not self._hidden:
            self.text.append(data)


@pytest.mark.parametrize("name", PAGES)
def test_the_math_is_typeset_offline(site, name):
    built = Page((site / name).read_text())
    shown = Page(dom(site / name))
    if name != "api.html":  # the API page has no formula; the others must have some
        assert built.math > 0, f"{name}: no math element in the page"
    assert shown.tex == built.math, f"{name}: {shown.tex} formulas typeset of {built.math}"
    assert shown.classes.count("MathJax_CHTML") == built.math
    errors = [c for c in shown.classes if "merror" in c.lower() or "noerror" in c.lower()]
    assert not errors, f"{name}: TeX errors {errors}"
    raw = RAW_TEX.findall(" ".join(shown.text))
    assert not raw, f"{name}: raw TeX in the visible text: {raw[:10]}"
    assert "failed to load" not in " ".join(shown.text).lower()


def _target(site: Path, page: Path, url: str) -> tuple[Path, str] | None:
    """The file and anchor an internal ``url`` of ``page`` names, or None for an external one."""
    parts = urlsplit(url)
    if parts.scheme or parts.netloc:
        return None
    path = (page.parent / unquote(parts.path)).resolve() if parts.path else page
    return path, unquote(parts.fragment)


@functools.cache
def _ids(path: Path) -> set:
    return Page(path.read_text()).ids


@pytest.mark.parametrize("name", PAGES)
def test_every_internal_link_and_image_resolves(site, name):
    page = site / name
    broken = []
    for url in Page(page.read_text()).urls:
        target = _target(site, page, url)
        if target is None:
            continue
        path, anchor = target
        if not path.is_relative_to(site.resolve()) or not path.is_file():
            broken.append(f"{url}: no file {path}")
        elif anchor and path.suffix == ".html" and anchor not in _ids(path):
            broken.append(f"{url}: no id {anchor!r} in {path.relative_to(site.resolve())}")
    assert not broken, f"{name}: {sorted(set(broken))}"


#: added to a copy of a page: once MathJax has finished, every one of its web fonts (the faces it
#: declares with the site's URLs, "...w") is loaded, and what came of each is written in the page
FONT_PROBE = """<script>
(function wait() {
  if (!window.MathJax || !MathJax.Hub || !MathJax.Hub.Register) { return setTimeout(wait, 50); }
  MathJax.Hub.Register.StartupHook("End", function () {
    var web = [];
    document.fonts.forEach(function (f) {
      if (/^MJXc-TeX-.*w$/.test(f.family)) {
        web.push(f.load().then(function () { return [f.family, "loaded"]; },
                               function () { return [f.family, "error"]; }));
      }
    });
    Promise.all(web).then(function (fonts) {
      var pre = document.createElement("pre");
      pre.id = "font-probe";
      pre.textContent = JSON.stringify(fonts);
      document.body.appendChild(pre);
    });
  });
})();
</script>"""


def test_mathjax_web_fonts_load_from_the_site(site):
    """The fonts come from the site, not from the machine (the test machine may have them installed)."""
    page = site / "theory" / "manifold.html"
    probe = page.with_name("manifold.font-probe.html")
    probe.write_text(page.read_text().replace("</body>", FONT_PROBE + "</body>"))
    found = re.search(r'<pre id="font-probe">(.*?)</pre>', dom(probe), flags=re.S)
    assert found, "the probe never ran: MathJax did not finish"
    fonts = dict(json.loads(found.group(1).replace("&quot;", '"')))
    assert {"MJXc-TeX-main-Rw", "MJXc-TeX-math-Iw", "MJXc-TeX-size1-Rw"} <= set(fonts), fonts
    assert set(fonts.values()) == {"loaded"}, {f: s for f, s in fonts.items() if s != "loaded"}


def test_screenshots(site, tmp_path_factory, capsys):
    """A picture of each page as a reader sees it, for a person to look at (the path is printed)."""
    shots = tmp_path_factory.mktemp("screenshots")
    for name in PAGES:
        png = shots / (name.replace("/", "-").removesuffix(".html") + ".png")
        _chromium(f"--screenshot={png}", "--window-size=1280,2000", "--hide-scrollbars", (site / name).as_uri())
        head = png.read_bytes()[:24]
        assert head[:8] == b"\x89PNG\r\n\x1a\n", png
        assert (int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")) == (1280, 2000), png
    with capsys.disabled():
        print(f"\nscreenshots of the site: {shots}")
