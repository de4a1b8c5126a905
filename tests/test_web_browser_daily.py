"""``ttbi serve`` for daily work (issue 34), in Chromium through Playwright (Debian's system
``chromium``, offline: every request that is not to the loopback server is blocked and asserted
absent), one test per numbered item of the issue:

1 a restart keeps and serves every finished job; 2 retention is explicit (nothing removed
unasked, the page lists what would go and asks; Delete is a button and an API call); 3 a job
whose folder vanished is shown as such; 4 a page of another origin or a file:// page starts no
job; 5 ``case_file`` is refused; 6 CSP / nosniff / frame-ancestors, a usable URL and the token
moved to a cookie beyond loopback; 7 the page at 800 px; 8 the server-gone state within 5 s and
the reconnect; 9 presets as the command line resolves them, a cleared required field, answers
cleared on an invalid case; 10 plots: units from the check catalogue, limit lines, 16 trains
in 16 colours, one axis per unit, an assessment compared with a screening, stages and ETA;
11 a report's line speed restored, a model too large at its field, an option's message at its
input, the job list's case, time and delete, keyboard datatips, the favicon; 12 the bridge
sketch with its supports, every file the job wrote offered for download.

Screenshots for docs/web.md only when TTBI_WEB_SCREENSHOTS names a folder."""
import dataclasses
import http.server
import json
import os
import shutil
import socketserver
import threading
import time
import urllib.parse
import urllib.request

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
sync_api = pytest.importorskip("playwright.sync_api")

from web_server import CHROMIUM, TINY_ASSESS, TINY_CASE, Server  # noqa: E402

import ttbi  # noqa: E402

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no system Chromium (apt-get install chromium)")
SHOTS = os.environ.get("TTBI_WEB_SCREENSHOTS")
expect = sync_api.expect
SCREEN_FAST = {"trains": ["hslm_a1"], "speeds_kmh": [200.0]}


def shot(page, name):
    if SHOTS:
        os.makedirs(SHOTS, exist_ok=True)
        page.screenshot(path=os.path.join(SHOTS, f"web_{name}.png"), full_page=True)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return str(tmp_path_factory.mktemp("store"))


@pytest.fixture(scope="module")
def server(store):
    s = Server("--jobs-dir", store)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


class Page:
    """A page of the server in its own context: only loopback requests, no JavaScript error,
    dialogs (the delete confirmations) accepted."""

    def __init__(self, browser, url, width=1280):
        self.ctx = browser.new_context(accept_downloads=True, viewport={"width": width, "height": 900})
        self.blocked, self.errors = [], []

        def only_loopback(route):
            if urllib.parse.urlsplit(route.request.url).hostname in ("127.0.0.1", "localhost"):
                route.continue_()
            else:
                self.blocked.append(route.request.url)
                route.abort()
        self.ctx.route("**/*", only_loopback)
        self.pg = self.ctx.new_page()
        self.pg.on("pageerror", lambda e: self.errors.append(str(e)))
        self.pg.on("dialog", lambda d: d.accept())
        self.pg.goto(url + "/")
        expect(self.pg.locator("#f1")).not_to_have_text("…", timeout=20_000)

    def close(self, errors_ok=False):
        self.ctx.close()
        assert self.blocked == [], f"the page tried to reach beyond this machine: {self.blocked}"
        assert errors_ok or self.errors == [], f"JavaScript errors: {self.errors}"


@pytest.fixture
def page(browser, server):
    p = Page(browser, server.url)
    yield p.pg
    p.close()


def _job(server, kind, options, case=TINY_CASE, wait=True):
    st, r = server.request("POST", "/api/jobs", {"kind": kind, "case": case, "options": options})
    assert st == 202, r
    return server.wait(r["id"]) if wait else r


def _set(page, path, value):
    page.evaluate(f"document.querySelector('#f-{path.replace('.', '-')}').closest('fieldset').classList.remove('collapsed')")
    loc = page.locator(f"#f-{path.replace('.', '-')}")
    if loc.evaluate("e => e.tagName") == "SELECT":
        loc.select_option(label=value)
    else:
        loc.fill(value)


def _f1(case_dict):
    f, _ = ttbi.modes(ttbi.Case.from_dict(case_dict), n=6, system="bridge")
    return f"{f[0]:.3f} Hz"


# ----------------------------------------------------------------------------- 1-3 lost work
def test_1_a_restart_keeps_and_serves_every_finished_job(browser, tmp_path):
    store = str(tmp_path / "jobs")
    first = Server("--jobs-dir", store)
    done = [_job(first, "screen", SCREEN_FAST), _job(first, "run", {"speed_kmh": 150.0})]
    files = {s["id"]: s["files"] for s in done}
    assert first.stop()[0] == 0
    # The run job as a release before the verdicts' words wrote it: its checks without them.
    summary_path = os.path.join(store, done[1]["id"], "out", "summary.json")
    with open(summary_path, encoding="utf-8") as fh:
        written = json.load(fh)
    words = {k: c["verdict_words"] for k, c in written["checks"].items()}
    assert words and all(w != "—" for w in words.values())
    old = {**written, "checks": {k: {n: v for n, v in c.items() if n not in ("verdict", "verdict_words")}
                                 for k, c in written["checks"].items()}}
    with open(summary_path, "w", encoding="utf-8") as fh:
        json.dump(old, fh)
    old_bytes = open(summary_path, "rb").read()
    second = Server("--jobs-dir", store)
    try:
        # The page reads the old file with the words a new job writes; the file is served as filed.
        st, view = second.request("GET", f"/api/jobs/{done[1]['id']}/files/summary.json?inline=1")
        assert st == 200 and {k: c["verdict_words"] for k, c in view["checks"].items()} == words
        st, raw = second.request("GET", f"/api/jobs/{done[1]['id']}/files/summary.json")
        assert st == 200 and raw == old and open(summary_path, "rb").read() == old_bytes
        st, listed = second.request("GET", "/api/jobs")
        assert {j["id"]: j["status"] for j in listed["jobs"]} == {s["id"]: "done" for s in done}
        for jid, names in files.items():
            for n in names:
                assert second.request("GET", f"/api/jobs/{jid}/files/{n}")[0] == 200, n
        p = Page(browser, second.url)
        for s in done:
            expect(p.pg.locator(f"#jobs tr[data-id='{s['id']}'] .status")).to_have_text("done")
        p.pg.click(f"#jobs a[data-show='{done[1]['id']}']")
        expect(p.pg.locator("#downloads a[download='summary.json']")).to_be_visible()
        expect(p.pg.locator("#history-plot svg")).to_be_visible()
        for w in set(words.values()):  # the old job's table in words, not "—"
            expect(p.pg.locator("#checks-table tbody")).to_contain_text(w)
        p.close()
    finally:
        second.stop()


def test_2_retention_is_explicit_the_page_lists_what_would_go_and_asks(browser, tmp_path):
    store = str(tmp_path / "jobs")
    s = Server("--jobs-dir", store, "--keep-jobs", "1")
    try:
        ids = [_job(s, "screen", SCREEN_FAST)["id"] for _ in range(3)]
        assert sorted(os.listdir(store)) == sorted(ids)  # past the limit: nothing removed unasked
        st, listed = s.request("GET", "/api/jobs")
        assert listed["retention"] == {"keep": 1, "over_limit": ids[:2]}
        p = Page(browser, s.url)
        expect(p.pg.locator("#retention")).to_be_visible()
        for jid in ids[:2]:
            expect(p.pg.locator("#retention-text")).to_contain_text(jid[:8])
        shot(p.pg, "store")
        p.pg.click("#prune")  # (the confirmation accepted)
        expect(p.pg.locator("#jobs tbody tr")).to_have_count(1)
        assert os.listdir(store) == [ids[2]]
        p.pg.click(f"#jobs button[data-delete='{ids[2]}']")  # Delete: a button ...
        expect(p.pg.locator("#jobs tbody tr")).to_have_count(0)
        assert os.listdir(store) == []
        p.close()
        jid = _job(s, "screen", SCREEN_FAST)["id"]  # ... and an API call
        st, r = s.request("DELETE", f"/api/jobs/{jid}")
        assert st == 200 and r["removed"] and not os.path.exists(os.path.join(store, jid))
        assert s.request("GET", f"/api/jobs/{jid}")[0] == 404
    finally:
        s.stop()


def test_3_a_job_whose_folder_vanished_is_shown_as_such(browser, server, store):
    jid = _job(server, "screen", SCREEN_FAST)["id"]
    shutil.rmtree(os.path.join(store, jid))
    st, s = server.request("GET", f"/api/jobs/{jid}")
    assert st == 200 and s["status"] == "missing" and "gone" in s["error"] and s["files"] == []
    assert server.request("GET", f"/api/jobs/{jid}/files/screen.csv")[0] == 404
    p = Page(browser, server.url)
    expect(p.pg.locator(f"#jobs tr[data-id='{jid}'] .status")).to_contain_text("missing")
    p.pg.click(f"#jobs a[data-show='{jid}']")
    expect(p.pg.locator("#verdict")).to_contain_text("gone")
    p.close()  # (no JavaScript error: the page fixture's check)


# ----------------------------------------------------------------------------- 4-6 security
class _OtherSite:
    """A page served from another local port (another origin)."""

    def __init__(self, html):
        body = html.encode()

        class H(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *a):
                pass
        self.httpd = socketserver.TCPServer(("127.0.0.1", 0), H)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


def _forging_page(server):
    body = json.dumps({"kind": "screen", "case": TINY_CASE, "options": SCREEN_FAST})
    return (f"<html><body><script>window.done = Promise.all(["
            f"fetch('{server.url}/api/jobs', {{method: 'POST', mode: 'no-cors', headers: {{'Content-Type': 'text/plain'}}, "
            f"body: {json.dumps(body)}}}).catch(e => 'blocked'),"
            f"fetch('{server.url}/api/jobs', {{method: 'POST', mode: 'cors', headers: {{'Content-Type': 'application/json'}}, "
            f"body: {json.dumps(body)}}}).catch(e => 'blocked')]).then(() => 'tried');</script></body></html>")


def test_4_another_origin_and_a_file_page_start_no_job(browser, server, tmp_path):
    before = len(server.request("GET", "/api/jobs")[1]["jobs"])
    body = json.dumps({"kind": "screen", "case": TINY_CASE, "options": SCREEN_FAST}).encode()
    for headers, status in (({"Content-Type": "text/plain", "Origin": "http://evil.example"}, 403),
                            ({"Content-Type": "text/plain"}, 415), ({"Content-Type": "application/json", "Origin": "null"}, 403),
                            ({"Content-Type": "application/json", "Origin": "http://127.0.0.1:1"}, 403)):
        st, r = server.request("POST", "/api/jobs", raw=body, headers=headers)
        assert st == status and r["errors"][0]["message"], (headers, st, r)
    other = _OtherSite(_forging_page(server))
    html = tmp_path / "forge.html"
    html.write_text(_forging_page(server))
    try:
        ctx = browser.new_context()  # (no loopback filter: these pages are the attackers)
        for url in (other.url, html.as_uri()):
            pg = ctx.new_page()
            pg.goto(url)
            assert pg.evaluate("window.done") == "tried"
            pg.close()
        ctx.close()
    finally:
        other.close()
    time.sleep(0.5)
    assert len(server.request("GET", "/api/jobs")[1]["jobs"]) == before  # no job started


def test_5_case_file_in_options_is_refused(page, server):
    before = len(server.request("GET", "/api/jobs")[1]["jobs"])
    r = page.evaluate("""async () => { const r = await fetch('/api/jobs', {method: 'POST', headers: {'Content-Type': 'application/json'},
        body: JSON.stringify({kind: 'assess', case: {}, options: {line_speed_kmh: 200, case_file: '/etc/passwd'}})});
        return [r.status, await r.json()]; }""")
    assert r[0] == 422 and r[1]["errors"][0]["field"] == "options.case_file", r
    assert "content" in r[1]["errors"][0]["message"] and "passwd" not in json.dumps(r[1])
    assert len(server.request("GET", "/api/jobs")[1]["jobs"]) == before


def test_6_security_headers_and_the_token_moves_to_a_cookie_beyond_loopback(browser, server):
    with urllib.request.urlopen(server.url + "/", timeout=10) as r:
        csp = r.headers["Content-Security-Policy"]
        assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp
        assert r.headers["X-Content-Type-Options"] == "nosniff"
    assert server.request("GET", "/api/nothing")[0] == 404  # (the headers on every answer: a 404 too)
    s = Server("--host", "0.0.0.0")
    try:
        assert "0.0.0.0" not in s.url and "?token=" in s.url, s.url
        port, token = urllib.parse.urlsplit(s.url).port, urllib.parse.parse_qs(urllib.parse.urlsplit(s.url).query)["token"][0]
        local = f"http://127.0.0.1:{port}"
        p = Page.__new__(Page)
        p.ctx = browser.new_context(viewport={"width": 1280, "height": 900})
        p.blocked, p.errors = [], []
        p.pg = p.ctx.new_page()
        p.pg.on("pageerror", lambda e: p.errors.append(str(e)))
        p.pg.goto(f"{local}/?token={token}")
        expect(p.pg.locator("#f1")).to_have_text(_f1({}), timeout=20_000)
        assert p.pg.url == f"{local}/"  # the token left the URL ...
        cookies = {c["name"]: c for c in p.ctx.cookies()}
        assert cookies["ttbi_token"]["value"] == token and cookies["ttbi_token"]["httpOnly"]  # ... for a cookie
        p.close()
        assert urllib.request.Request(f"{local}/api/presets") and _status(f"{local}/api/presets") == 401
    finally:
        s.stop()


def _status(url):
    try:
        return urllib.request.urlopen(url, timeout=10).status
    except urllib.error.HTTPError as e:
        return e.code


# ----------------------------------------------------------------------------- 7-8 the page
@pytest.fixture(scope="module")
def assess_job(server):
    return _job(server, "assess", {**TINY_ASSESS, "universal": ["HSLM-A1", "HSLM-A2", "HSLM-A3"]})


def test_7_at_800_px_every_input_is_readable_and_nothing_scrolls_sideways(browser, server, assess_job):
    p = Page(browser, server.url, width=800)
    p.pg.click(f"#jobs a[data-show='{assess_job['id']}']")
    expect(p.pg.locator("#checks-table tbody tr").first).to_be_visible()
    p.pg.evaluate("document.querySelectorAll('fieldset').forEach(f => f.classList.remove('collapsed'))")
    for kind in ("assess", "screen", "run"):
        p.pg.select_option("#job-kind", kind)
        narrow = p.pg.evaluate("""() => [...document.querySelectorAll('input, select')]
            .filter(e => !['checkbox', 'radio', 'hidden'].includes(e.type) && e.offsetParent !== null)
            .map(e => [e.id, e.getBoundingClientRect().width]).filter(([id, w]) => w < 60)""")
        assert narrow == [], narrow
        widths = p.pg.evaluate("[document.documentElement.scrollWidth, document.documentElement.clientWidth]")
        assert widths[0] <= widths[1], widths
        over = p.pg.evaluate("""() => [...document.querySelectorAll('table, .plot svg, .field')].filter(e => e.offsetParent !== null
            && e.getBoundingClientRect().right > e.closest('section').getBoundingClientRect().right + 0.5).map(e => e.id || e.className)""")
        assert over == [], over  # nothing wider than its panel
    shot(p.pg, "800px")
    p.pg.set_viewport_size({"width": 1920, "height": 1000})  # the other end of the range
    p.pg.click(f"#jobs a[data-show='{assess_job['id']}']")
    expect(p.pg.locator("#check-plot svg")).to_be_visible()
    widths = p.pg.evaluate("[document.documentElement.scrollWidth, document.documentElement.clientWidth]")
    assert widths[0] <= widths[1], widths
    p.close()


def test_8_the_server_gone_shows_within_5_s_and_the_page_reconnects(browser):
    s = Server()
    port = urllib.parse.urlsplit(s.url).port
    p = Page(browser, s.url)
    s.stop()
    t0 = time.monotonic()
    expect(p.pg.locator("#offline")).to_be_visible(timeout=5_000)
    assert time.monotonic() - t0 < 5.0
    expect(p.pg.locator("#run")).to_be_disabled()
    shot(p.pg, "offline")
    back = Server("--port", str(port))
    try:
        expect(p.pg.locator("#offline")).to_be_hidden(timeout=10_000)
        expect(p.pg.locator("#run")).to_be_enabled()
        p.pg.select_option("#job-kind", "screen")
        p.pg.fill("#opt-trains", "hslm_a1")
        p.pg.fill("#opt-speeds", "200")
        p.pg.click("#run")
        expect(p.pg.locator("#progress-text")).to_contain_text("done", timeout=60_000)
    finally:
        back.stop()
    p.close(errors_ok=True)  # (the failed requests of a server gone are the point here)


# ----------------------------------------------------------------------------- 9-12
def test_9_presets_as_the_command_line_resolves_them_and_a_cleared_field_is_an_error(page):
    _set(page, "train.preset", "hslm_a1")
    cli = ttbi.case_to_dict(ttbi.Case.from_dict({"train": {"preset": "hslm_a1"}}))["train"]
    expect(page.locator("#f-train-cars")).to_have_value(str(cli["cars"]))
    expect(page.locator("#f-train-speed_kmh")).to_have_value(f"{cli['speed_kmh']:g}")
    expect(page.locator("#f1")).to_have_text(_f1({"train": {"preset": "hslm_a1"}}))
    _set(page, "bridge.spans_m", "")
    expect(page.locator("#err-bridge-spans_m")).to_contain_text("bridge.spans_m: required")
    expect(page.locator("#f1")).to_have_text("—")
    _set(page, "bridge.spans_m", "-5")  # an invalid case: no answer of the previous one is left
    expect(page.locator("#err-bridge-spans_m")).to_contain_text("must be > 0")
    expect(page.locator("#f1")).to_have_text("—")
    expect(page.locator("#flowchart")).to_have_text("—")


def test_10_plots_units_limits_16_trains_one_axis_per_unit_compare_and_progress(page, server, assess_job):
    from ttbi.assessment.report_figures import CHECK_TITLES
    from ttbi.evaluation.checks import deck_acceleration_limit
    from ttbi.web.engine import ASSESS_STAGES
    trains = list(ttbi.trains.LIBRARY)
    assert len(trains) >= 16
    sc = _job(server, "screen", {"trains": trains, "speeds_kmh": "150:250:50"})
    run = _job(server, "run", {"speed_kmh": 150.0})
    page.reload()
    page.click(f"#jobs a[data-show='{sc['id']}']")
    expect(page.locator("#check-plot .legend li:not(.muted)")).to_have_count(len(trains))
    colours = page.evaluate("[...document.querySelectorAll('#check-plot .legend .swatch')].map(s => s.style.borderTopColor)")
    assert len(set(colours)) == len(trains), colours
    unit = ttbi.checks.catalogue().set_index("name").loc["deck_acceleration", "unit"]  # the one source of units
    assert unit == "m/s2" and CHECK_TITLES["deck_acceleration"][0].startswith("deck acceleration")
    expect(page.locator("#check-plot svg .ylabel")).to_have_text("deck acceleration (m/s²)")
    expect(page.locator("#check-plot svg .xlabel")).to_have_text("train speed (km/h)")
    limit = deck_acceleration_limit(ttbi.Case.from_dict(TINY_CASE))[0]
    expect(page.locator("#check-plot svg text").filter(has_text=f"limit {limit:g}")).to_have_count(1)
    page.click(f"#jobs a[data-show='{run['id']}']")  # a passage: displacement and acceleration apart
    expect(page.locator("#history-plot svg .ylabel")).to_contain_text("(mm)")
    expect(page.locator("#history-plot-2 svg .ylabel")).to_contain_text("(m/s²)")
    page.click(f"#jobs a[data-show='{assess_job['id']}']")  # an assessment compared with a screening
    page.locator(f"#jobs input.compare[data-id='{assess_job['id']}']").check()
    page.locator(f"#jobs input.compare[data-id='{sc['id']}']").check()
    expect(page.locator("#check-plot svg")).to_contain_text("two runs compared")
    expect(page.locator("#check-plot .legend li").filter(has_text="(assess)").first).to_be_visible()
    expect(page.locator("#check-plot .legend li").filter(has_text="(screen)").first).to_be_visible()
    # progress names the stage; a counter gives an ETA
    page.evaluate("window.seen = []; new MutationObserver(() => window.seen.push(document.querySelector('#progress-text')"
                  ".textContent)).observe(document.querySelector('#progress-text'), {childList: true, characterData: true, subtree: true})")
    page.select_option("#job-kind", "assess")
    page.fill("#line-speed", "120")
    for path, v in (("bridge.spans_m", "15"), ("track.preset", "none"), ("solver.dt_s", "0.002")):
        _set(page, path, v)
    page.fill("#opt-universal", "HSLM-A1,HSLM-A2")
    page.fill("#opt-speed-step", "20")
    page.uncheck("#opt-figures")
    page.uncheck("#opt-interaction")
    ids = set(page.evaluate("Object.keys(state.jobs)"))
    page.click("#run")
    page.wait_for_function("ids => Object.values(state.jobs).some(j => !ids.includes(j.id) && j.status === 'done')",
                           arg=list(ids), timeout=120_000)
    seen = page.evaluate("window.seen")
    assert any(label in t for t in seen for _, _, label in ASSESS_STAGES), (seen, page.inner_text("#job-error"))
    page.select_option("#job-kind", "run")
    page.fill("#opt-speed", "5")  # the seed train at 5 km/h: minutes, counted in time steps
    _set(page, "track.preset", "ballasted")
    page.click("#run")
    expect(page.locator("#progress-text")).to_contain_text("the passage (interaction model)", timeout=30_000)
    expect(page.locator("#progress-text")).to_contain_text("left in this stage", timeout=30_000)
    page.click("#cancel")
    expect(page.locator("#progress-text")).to_contain_text("cancelled", timeout=10_000)


def test_11_report_line_speed_field_messages_job_list_keyboard_and_favicon(page, server, assess_job, tmp_path):
    st, html = server.request("GET", f"/api/jobs/{assess_job['id']}/files/report.html")
    (tmp_path / "report.html").write_bytes(html)
    page.fill("#line-speed", "77")
    page.set_input_files("#upload", str(tmp_path / "report.html"))
    expect(page.locator("#line-speed")).to_have_value(f"{TINY_ASSESS['line_speed_kmh']:g}")
    expect(page.locator("#f-bridge-spans_m")).to_have_value("15")
    _set(page, "solver.dt_s", "1e-7")  # a model too large: its message at a field it names
    expect(page.locator(".field.bad .error")).to_contain_text("too large", timeout=10_000)
    expect(page.locator("#case-error")).to_have_text("")
    _set(page, "solver.dt_s", "0.002")
    page.select_option("#job-kind", "assess")
    page.fill("#opt-speed-step", "0.0001")
    page.click("#run")
    expect(page.locator("#job-error")).to_contain_text("options.speed_step_kmh")
    expect(page.locator("#opt-speed-step")).to_have_class("bad")
    # the EN 15528 line categories (item 12): an unknown one refused at its own field, before a job
    page.fill("#opt-speed-step", "10")
    page.fill("#opt-line-categories", "D4, Z9")
    page.click("#run")
    expect(page.locator("#job-error")).to_contain_text("options.line_categories")
    expect(page.locator("#opt-line-categories")).to_have_class("bad")
    page.fill("#opt-line-categories", "")
    row = page.locator(f"#jobs tr[data-id='{assess_job['id']}']")
    expect(row.locator("td.case")).to_contain_text("15 m")
    expect(row.locator("td").nth(3)).not_to_have_text("")
    expect(row.locator("button[data-delete]")).to_be_visible()
    page.click(f"#jobs a[data-show='{assess_job['id']}']")
    svg = page.locator("#check-plot svg")
    expect(svg).to_have_attribute("aria-label", "deck acceleration (m/s²): deck acceleration (m/s²) against train speed (km/h); "
                                                 "arrow keys move along the points, Enter pins a value")
    svg.focus()
    page.keyboard.press("ArrowRight")
    expect(page.locator("#check-plot .tip")).to_contain_text("train speed (km/h) =")
    page.keyboard.press("Enter")
    expect(page.locator("#check-plot .datatip")).to_have_count(1)
    svg.click(position={"x": 300, "y": 120})
    page.mouse.move(5, 5)  # datatips stay when the mouse leaves
    expect(page.locator("#check-plot .datatip")).to_have_count(2)
    with urllib.request.urlopen(server.url + "/favicon.ico", timeout=10) as r:
        assert r.status == 200 and r.headers["Content-Type"].startswith("image/svg+xml")


def test_12_the_bridge_sketch_has_its_supports_and_every_file_is_offered(page, server, assess_job):
    _set(page, "bridge.spans_m", "20, 25")
    expect(page.locator("#bridge-sketch svg .deck")).to_have_count(2)
    expect(page.locator("#bridge-sketch svg .support")).to_have_count(4)  # two simply supported decks
    expect(page.locator("#bridge-sketch svg")).to_contain_text("25 m")
    page.click(f"#jobs a[data-show='{assess_job['id']}']")
    expect(page.locator("#downloads a")).to_have_count(len(assess_job["files"]))
    assert page.locator("#downloads a").all_inner_texts() == assess_job["files"]
    # the spreadsheet is offered as the assessment offers it
    assert "xlsx" in {f.name for f in dataclasses.fields(ttbi.AssessOptions)}
    expect(page.locator("#xlsx-choice")).to_be_visible()
