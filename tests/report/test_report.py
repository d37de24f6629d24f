"""gfstool report: the HTML of a short seeded tune, its content, and the page in a real browser (headless
Chromium over the DevTools protocol): no console error, no request leaving the file, the slider moving the
highlighted rules, and a screenshot that is not blank and has the expected layout."""

from __future__ import annotations

import json
import os
import re
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app

sys.path.insert(0, os.path.dirname(os.path.dirname(__file__)))
from browser import Browser, chromium_path, file_url  # noqa: E402

runner = CliRunner()
import plotly  # noqa: E402,F401  (the report extra is in the test extra: a missing plotly fails, never skips)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    d = tmp_path_factory.mktemp("run")
    r = runner.invoke(app, ["tune", str(root / "specs/cart.yaml"), "--generations", "2", "--population", "6",
                            "--set", "plant.params.horizon=60", "--set", "ga.thesis=true", "--seed", "5", "--out",
                            str(d / "run"), "--json"])
    assert r.exit_code == 0, r.output
    out = d / "report.html"
    r = runner.invoke(app, ["report", str(d / "run"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    return d / "run", out


def _payload(text: str) -> dict:
    m = re.search(r"<script type='application/json' id='gfs-data'>(.*?)</script>", text, re.S)
    return json.loads(m.group(1))


def test_report_content(report):
    run, out = report
    text = out.read_text()
    for anchor in ("sec-spec", "sec-history", "sec-best", "sec-partitions", "sec-surface", "sec-responses",
                   "sec-coverage", "sec-instant", "t-slider", "rules-now", "thesis"):
        assert f"id='{anchor}'" in text, anchor
    assert "<script src=" not in text and "<link" not in text  # everything inline
    data = _payload(text)
    assert set(data["figures"]) == {"history", "partitions", "surface", "responses", "slider-plot"}
    names = [t["name"] for t in data["figures"]["partitions"]["data"]]
    for term in ("Far", "Close", "VeryClose", "Negative", "Zero", "Positive"):  # before and after tuning
        assert f"{term} tuned" in names and f"{term} before" in names
    assert {t["name"] for t in data["figures"]["responses"]["data"]} == {"tuned", "before (spec's FIS)"}
    hist = data["figures"]["history"]["data"][0]
    assert hist["name"] == "best" and len(hist["x"]) == 3  # generations 0, 1, 2
    run_json = json.loads((run / "run.json").read_text())
    assert [r["index"] for r in run_json["prune_candidates"]] == [1]
    tr = data["trace"]
    assert len(tr["t"]) == len(tr["strength"]) and len(tr["strength"][0]) == 9
    ws = np.array(tr["weight_share"], dtype=float)[..., 0]
    assert np.allclose(ws.sum(axis=1), 1.0, atol=1e-9)
    assert "if x2 is Far and v2 is Positive then F is Positive" in text
    assert "GA-tuned" in text and "hand-tuned" in text  # the case's after-tune table


def test_missing_plotly_is_one_line(report, monkeypatch):
    for name in [m for m in sys.modules if m == "plotly" or m.startswith("plotly.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "plotly", None)  # import plotly -> ImportError
    r = runner.invoke(app, ["report", str(report[0])])
    assert r.exit_code == 1 and r.output.strip() == ("error: gfstool report needs the 'report' extra (plotly is not installed): "
                                                "pip install 'gfstool[report]'")


def test_not_a_run_dir(tmp_path):
    r = runner.invoke(app, ["report", str(tmp_path)])
    assert r.exit_code != 0 and "not a run directory" in r.output and "Traceback" not in r.output


FIRED = "Array.from(document.querySelectorAll('#rules-now tr.rule.fired')).map(r => +r.dataset.rule)"


def _move(page, k: int) -> None:
    page.eval(f"(function(){{const s = document.getElementById('t-slider'); s.value = {k}; "
              "s.dispatchEvent(new Event('input')); return 1;})()")


def test_report_in_chromium(report, tmp_path):
    if chromium_path() is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs it)")
        pytest.skip("no chromium")
    import websocket  # noqa: F401  (websocket-client, in the test extra)
    _, out = report
    data = _payload(out.read_text())
    t = np.array(data["trace"]["t"])
    with Browser() as b:
        page = b.open(file_url(out))
        page.wait_for("document.body.dataset.ready === '1'")
        assert page.eval("document.querySelectorAll('div.plot .main-svg').length") >= 5  # plotly drew
        seen = {}
        for when in (5.0, 25.0, 50.0):  # bang-bang (Far), braking (Close), damping (VeryClose)
            k = int(np.searchsorted(t, when))
            _move(page, k)
            seen[when] = page.eval(FIRED)
            label = page.eval("document.getElementById('t-now').textContent")
            assert label.startswith(f"t = {t[k]:.6g}"[:8])
            x = page.eval("document.getElementById('slider-plot').layout.shapes[0].x0")
            assert x == pytest.approx(t[k])
        assert seen[5.0] == [3] and seen[25.0] == [6] and 8 in seen[50.0] and seen[50.0] != seen[25.0]
        png = page.screenshot(1200, 900)
        boxes = page.eval("JSON.stringify(['sec-spec','history','partitions'].map(function(id){"
                          "const r = document.getElementById(id).getBoundingClientRect();"
                          "return [r.left, r.top, r.width, r.height];}))")
        page.eval("document.getElementById('sec-instant').scrollIntoView()")
        png2 = page.screenshot(1200, 900)
        assert page.errors == []
        outside = [u for u in page.requests if not u.startswith(("file:", "data:", "about:"))]
        assert outside == []
    (tmp_path / "top.png").write_bytes(png)
    (tmp_path / "slider.png").write_bytes(png2)
    import matplotlib.image as mpimg

    for shot in ("top.png", "slider.png"):
        img = mpimg.imread(tmp_path / shot)[..., :3]
        assert img.shape[:2] == (900, 1200)
        ink = (img.mean(axis=-1) < 0.9).mean()
        assert 0.02 < ink < 0.6, (shot, ink)  # not blank, not a solid block
    # layout: the spec table is at the top left, the GA history plot below it, as wide as the page's column
    img = mpimg.imread(tmp_path / "top.png")[..., :3]
    (sl, st, sw, sh), (hl, ht, hw, hh) = json.loads(boxes)[:2]
    assert st < 150 and sl < 100 and ht > st + sh and hw > 900
    spec_px = img[int(st):int(st + sh), int(sl):int(sl + sw)]
    assert (spec_px.mean(axis=-1) < 0.6).mean() > 0.01  # text in the table
    if ht + hh < 900:
        plot_px = img[int(ht):int(ht + hh), int(hl):int(hl + hw)]
        assert np.unique((plot_px * 8).astype(int).reshape(-1, 3), axis=0).shape[0] > 8  # coloured traces
