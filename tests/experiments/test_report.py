"""The report: HTML and Markdown content, and a real headless-browser check of the HTML."""

from __future__ import annotations

import json
import os
import select
import subprocess
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
)
from anticipation.experiments.driver.report import (
    derived_rows,
    format_value,
    render_from_results,
    render_html,
    render_markdown,
    table_columns,
)
from anticipation.experiments.driver.reproduce import reproduce

CHROMIUM = Path("/usr/bin/chromium")

# ------------------------------------------------------------------ a run to report on


LONG_CELL = "a table cell of more than 160 characters, " * 6
"""Tables are never cut off with an ellipsis (issue 19: P2 Table 1's cells were)."""


def fig7(ctx: RunContext) -> ExperimentResult:
    """A toy 'rollout' experiment with a still figure and an animated one."""
    rng = np.random.default_rng(ctx.seed_for("fig7"))
    png, rel_png = ctx.figure_path("toy_errors.png")
    iio.imwrite(png, (rng.random((30, 40, 3)) * 255).astype(np.uint8))
    gif, rel_gif = ctx.figure_path("toy rollout.gif")  # a space: links must be quoted
    frames = (rng.random((6, 40, 40, 3)) * 255).astype(np.uint8)
    iio.imwrite(gif, frames, loop=0, duration=150)
    return ExperimentResult(
        id="p1.fig7",
        title="P1 Fig. 7: denoised vs raw rollout <of a turn>",
        values={"error_step20": {"raw": 0.31, "denoised": 0.12}, "curve": list(range(20))},
        paper={"error_step20": {"raw": 0.3}, "steps": 20},
        targets=[
            Target(
                "denoised closer to the truth than raw at step 20",
                0.12,
                True,
                paper=0.1,
                basis="paper",
            ),
            Target("raw error < 0.05 at step 20", 0.31, False, caveat="rests on one run"),
        ],
        figures=[
            Figure(rel_png, "The paper showed errors growing; this run shows noise & more."),
            Figure(rel_gif, "The paper showed a sequence; this run animates it."),
        ],
        tables={
            "table1": [
                {"method": "SA", "found": 0.93, "found (paper)": 1.0, "cost": 2.5},
                {"method": "Powell", "found": 0.81, "cost": 3.0},
            ],
            "runs": [{"run": "a|b", "steps": 265, "long": LONG_CELL}],
        },
        notes="Raw rollouts fade as in the paper.",
    )


def p2_table(ctx: RunContext) -> ExperimentResult:
    return ExperimentResult(
        id="p2.table1",
        title="P2 Table 1",
        tables={"table1": [{"method": "SA", "exact": 0.9}, {"method": "Powell", "exact": 0.7}]},
        paper={"table1": [{"method": "Powell", "exact": 0.75}, {"method": "SA", "exact": 0.95}]},
    )


def broken(ctx: RunContext) -> ExperimentResult:
    raise RuntimeError("chain diverged at step 3")


EXPERIMENTS = {
    e.id: e
    for e in [
        Experiment("p1.fig7", "p1", "P1 Fig. 7", fig7),
        Experiment("p2.table1", "p2", "P2 Table 1", p2_table),
        Experiment("p3.fig4", "p3", "P3 Fig. 4", broken),
    ]
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    outcome = reproduce(
        out, scale="tiny", seed=4, workers=1, progress=False, experiments=EXPERIMENTS
    )
    assert outcome.failed == ["p3.fig4"]
    return out


@pytest.fixture(scope="module")
def results(run_dir) -> dict:
    return json.loads((run_dir / "results.json").read_text())


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack: list[str] = []
        self.images: list[str] = []
        self.ids: list[str] = []
        self.problems: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.append(attrs["id"])
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag not in ("meta", "br", "hr", "link"):
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
        else:
            self.stack.pop()


# ------------------------------------------------------------------------------ HTML


def test_html_is_well_formed_and_links_only_files_beside_it(run_dir):
    page = (run_dir / "report.html").read_text()
    parser = _Collect()
    parser.feed(page)
    assert parser.problems == [] and parser.stack == []
    assert len(parser.ids) == len(set(parser.ids))
    assert {"p1", "p2", "p3", "p1.fig7", "p2.table1", "p3.fig4", "timings"} <= set(parser.ids)
    assert parser.images == ["figures/toy_errors.png", "figures/toy%20rollout.gif"]
    from urllib.parse import unquote

    for src in parser.images:
        assert (run_dir / unquote(src)).is_file()
    assert "http://" not in page and "https://" not in page and "<script" not in page


def test_html_states_run_targets_figures_tables_and_failures(run_dir, results):
    page = (run_dir / "report.html").read_text()
    for text in ("tiny", "seed", "AMD" if "AMD" in results["machine"]["cpu"] else "cores"):
        assert text in page
    assert results["machine"]["executor"] in page
    assert results["machine"]["cpu_kernels"] in ("numba", "torch")
    assert f"small batches on the {results['machine']['cpu_kernels']} CPU kernels" in page
    assert "P1 — H. Hoffmann (2007)" in page and "P3 — E. Wieser and G. Cheng" in page
    # Targets, written out, with the measured value and a plain MET / MISSED.
    assert "denoised closer to the truth than raw at step 20" in page
    assert '<span class="met">MET</span>' in page and '<span class="missed">MISSED</span>' in page
    # Each target twice: in the overview at the top and in its experiment.
    assert page.count('class="met"') == 2 and page.count('class="missed"') == 2
    assert page.count('<span class="caveat">rests on one run</span>') == 2
    assert page.count("<td>paper&#x27;s number</td>") == 2
    assert page.count("<td>project&#x27;s threshold</td>") == 2
    assert LONG_CELL.strip() in page
    # Captions with the scale; text is escaped.
    assert 'this run shows noise &amp; more. <span class="scale">[tiny scale]</span>' in page
    assert "&lt;of a turn&gt;" in page and "<of a turn>" not in page
    # The paper's column beside this run's.
    assert "<th>found · paper</th><th>found · this run</th><th>cost</th>" in page
    # Values next to the paper's: nested keys flattened, paper-only keys kept.
    assert '<code>error_step20.raw</code></td><td class="num">0.3</td><td class="num">0.31' in page
    assert '<code>steps</code></td><td class="num">20</td><td>—</td>' in page
    assert "20 values, 0 … 19, mean 9.5" in page
    # The raw value dump is collapsed, below the figures and tables.
    dump = page.index("<details><summary>all measured values")
    assert page.index("Table: runs") < dump < page.index("error_step20.raw")
    # The failure, plainly.
    assert "FAILED" in page and "RuntimeError: chain diverged at step 3" in page
    assert "Raw rollouts fade as in the paper." in page


def test_report_leads_with_the_missed_targets_then_the_met(run_dir):
    for name in ("report.html", "report.md"):
        page = (run_dir / name).read_text()
        top = page.index("Reproduction targets")
        missed, met = page.index("Missed (1)"), page.index("Met (1)")
        first_missed = page.index("raw error &lt;" if name.endswith("html") else "raw error <")
        first_met = page.index("denoised closer to the truth")
        assert top < missed < first_missed < met < first_met < page.index("P1 — H. Hoffmann")


def test_targets_refuse_unknown_kinds_and_bases():
    with pytest.raises(ValueError, match="basis"):
        Target("x", 1, True, basis="issue")
    with pytest.raises(ValueError, match="kind"):
        Target("x", 1, True, kind="check")
    t = Target("x", 1, True, basis="paper", caveat="c")
    assert Target.from_json(t.to_json()) == t


def test_paper_rows_given_apart_are_matched_by_row_label(run_dir):
    page = (run_dir / "report.html").read_text()
    section = page[page.index('id="p2.table1"') :]
    assert "<th>method</th><th>exact · paper</th><th>exact · this run</th>" in section
    sa = section[section.index("<td>SA</td>") :]
    assert sa.startswith('<td>SA</td><td class="num">0.95</td><td class="num">0.9</td>')


def test_markdown_has_the_same_content(run_dir):
    md = (run_dir / "report.md").read_text()
    assert "## P1 — H. Hoffmann (2007)" in md and "## P2 — " in md and "## P3 — " in md
    assert "![p1.fig7, figure 2](figures/toy%20rollout.gif)" in md
    met = (
        "denoised closer to the truth than raw at step 20 | paper's number | 0.1 | 0.12 | **MET** |"
    )
    missed = (
        "raw error < 0.05 at step 20 | project's threshold | — | 0.31 | "
        "**MISSED (rests on one run)** |"
    )
    assert f"| {met}" in md and f"| `p1.fig7` | {met}" in md
    assert f"| {missed}" in md and f"| `p1.fig7` | {missed}" in md
    assert "<details><summary>all measured values" in md and LONG_CELL.strip() in md
    assert "| method | found · paper | found · this run | cost |" in md
    assert "| a\\|b | 265 |" in md  # pipes inside cells are escaped
    assert "**FAILED** after" in md and "RuntimeError: chain diverged at step 3" in md
    assert "[tiny scale]" in md and "| scale | tiny |" in md


def test_report_renders_again_from_results_json(run_dir):
    before = (run_dir / "report.md").read_text()
    (run_dir / "report.md").unlink()
    render_from_results(run_dir)
    assert (run_dir / "report.md").read_text() == before


def test_report_of_a_run_without_experiments_still_renders(results):
    empty = {**results, "experiments": {}, "import_errors": [], "only": ["p2"]}
    assert "<h2>Summary</h2>" not in render_html(empty)
    assert "## Timings" in render_markdown(empty)


def test_p1_search_to_avoidance_step_ratio_is_derived_when_both_ran(results):
    def entry(values, status="ok"):
        return {**results["experiments"]["p1.fig7"], "status": status, "values": values}

    search = entry({"steps_total_depth10_per_run": [8000, 6000]})
    avoid = entry({"steps_total": {"per_run": [250, 250, 999]}})
    doc = {**results, "experiments": {"p1.fig16": search, "p1.fig13": avoid}}
    ((quantity, paper, ratio),) = derived_rows(doc)
    assert ratio == pytest.approx(7000 / 250)  # the runs both have: the first two
    assert "mean over 2 training run(s)" in quantity and paper == "about 30 (8001 / 265)"
    md, page = render_markdown(doc), render_html(doc)
    assert "### Across experiments" in md and "| 28 |" in md
    assert "<h3>Across experiments</h3>" in page
    # a twin pair gets its own row, named by its model; a twin alone pairs with nothing
    twins = {**doc["experiments"], "p1.fig16.transport": search, "p1.fig13.transport": avoid}
    rows = derived_rows({**results, "experiments": twins})
    assert [r[0].endswith("[transport model]") for r in rows] == [False, True]
    extra = {"p1.fig13.transport": avoid, "p1.fig16": search}
    assert derived_rows({**results, "experiments": extra}) == []
    # absent when either is missing, failed, or lacks depth 10
    failed = {"p1.fig16": search, "p1.fig13": entry({}, status="failed")}
    assert derived_rows({**results, "experiments": failed}) == []
    no_depth10 = {"p1.fig16": entry({"steps_total_depth9_per_run": [1]}), "p1.fig13": avoid}
    assert derived_rows({**results, "experiments": no_depth10}) == []
    assert "Across experiments" not in render_markdown(results)


def test_table_columns_pairs_paper_columns_and_keeps_unpaired_ones():
    cols, rows = table_columns(
        [{"n": 1, "mse": 0.5, "mse (paper)": 0.4, "note (paper)": "x"}, {"n": 2, "extra": 1}]
    )
    assert cols == ["n", "mse (paper)", "mse", "note (paper)", "extra"]
    cols, rows = table_columns([{"n": 1, "mse": 0.5}], [{"n": 1, "mse": 0.4}, {"n": 9, "mse": 1}])
    assert cols == ["n", "mse (paper)", "mse"] and rows == [
        {"n": 1, "mse": 0.5, "mse (paper)": 0.4}
    ]
    assert table_columns([]) == ([], [])


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30),
    lambda inner: (
        st.lists(inner, max_size=30) | st.dictionaries(st.text(max_size=6), inner, max_size=5)
    ),
    max_leaves=60,
)


@settings(max_examples=100, deadline=None)
@given(value=json_values, max_len=st.integers(10, 200))
def test_format_value_is_total_and_bounded(value, max_len):
    text = format_value(value, max_len)
    assert isinstance(text, str) and 0 < len(text) <= max(max_len, 1)


def test_format_value_examples():
    assert format_value(1234567.0) == "1.235e+06"
    assert format_value(0.0001234) == "1.234e-04"
    assert format_value(0.0) == "0"
    assert format_value(True) == "true"
    assert format_value(float("nan")) == "nan"


# ------------------------------------------------------------------ headless browser


class _DevTools:
    """A minimal Chrome DevTools Protocol client over ``--remote-debugging-pipe``.

    Chromium reads commands from fd 3 and writes replies and events to fd 4, each message a
    JSON object terminated by a NUL byte.
    """

    def __init__(self, chromium: Path, timeout: float = 60.0):
        self.deadline = time.monotonic() + timeout
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        self._profile = tempfile.TemporaryDirectory()

        def wire_pipes():  # in the child, before exec
            os.dup2(cmd_r, 3)
            os.dup2(out_w, 4)

        self.proc = subprocess.Popen(
            [
                str(chromium),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={self._profile.name}",
                "--remote-debugging-pipe",
                "about:blank",
            ],
            pass_fds=(3, 4),
            preexec_fn=wire_pipes,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(cmd_r)
        os.close(out_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []

    def _read_message(self) -> dict:
        while b"\0" not in self._buffer:
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._out_r], [], [], left)
            if ready:
                chunk = os.read(self._out_r, 1 << 16)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        message = json.loads(raw)
        if "method" in message:
            self.events.append(message)
        return message

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._cmd_w, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._read_message()
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def wait_event(self, method: str, since: int) -> dict:
        while True:
            for event in self.events[since:]:
                if event["method"] == method:
                    return event
            since = len(self.events)
            self._read_message()

    def close(self):
        try:
            self.call("Browser.close")
        except (RuntimeError, TimeoutError, OSError):
            pass
        for fd in (self._cmd_w, self._out_r):
            os.close(fd)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._profile.cleanup()


IMAGES_JS = (
    "JSON.stringify(Array.from(document.images).map("
    "i => ({src: i.getAttribute('src'), complete: i.complete, width: i.naturalWidth})))"
)


def load_in_browser(url: str) -> tuple[list[dict], list[str]]:
    """Load ``url`` in headless chromium; return its images' state and every error it logged.

    Errors are uncaught exceptions, ``console.error`` calls and log entries of level error
    (failed resource loads among them).
    """
    tools = _DevTools(CHROMIUM)
    try:
        targets = tools.call("Target.getTargets")["targetInfos"]
        page = next(t["targetId"] for t in targets if t["type"] == "page")
        session = tools.call("Target.attachToTarget", {"targetId": page, "flatten": True})[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            tools.call(f"{domain}.enable", session=session)
        since = len(tools.events)
        tools.call("Page.navigate", {"url": url}, session=session)
        tools.wait_event("Page.loadEventFired", since)
        value = tools.call(
            "Runtime.evaluate", {"expression": IMAGES_JS, "returnByValue": True}, session=session
        )["result"]["value"]
        images = json.loads(value)
    finally:
        tools.close()
    errors = []
    for event in tools.events:
        params = event.get("params", {})
        if event["method"] == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            errors.append(details.get("exception", {}).get("description") or details["text"])
        elif event["method"] == "Runtime.consoleAPICalled" and params["type"] in (
            "error",
            "assert",
        ):
            errors.append(json.dumps(params["args"])[:300])
        elif event["method"] == "Log.entryAdded" and params["entry"]["level"] == "error":
            errors.append(f"{params['entry']['text']} {params['entry'].get('url', '')}")
    return images, errors


needs_chromium = pytest.mark.skipif(
    not CHROMIUM.is_file(),
    reason="/usr/bin/chromium is not installed (Debian: apt-get install --no-install-recommends "
    "chromium, as the README's test command does)",
)


@pytest.mark.browser
@needs_chromium
def test_report_loads_in_a_real_browser_without_errors_and_shows_every_figure(run_dir, results):
    images, errors = load_in_browser((run_dir / "report.html").resolve().as_uri())
    assert errors == []
    n_figures = sum(len(e["figures"]) for e in results["experiments"].values())
    assert len(images) == n_figures == 2
    for image in images:
        assert image["complete"] and image["width"] > 0, image
    gif = next(p for p in (run_dir / "figures").iterdir() if p.suffix == ".gif")
    assert iio.improps(gif, index=None).shape[0] == 6  # the animation keeps all its frames


@pytest.mark.browser
@needs_chromium
def test_browser_check_catches_broken_images_and_script_errors(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text(
        '<!DOCTYPE html><html><head><meta charset="utf-8"><title>x</title></head><body>'
        '<img src="figures/missing.png"><script>console.error("bad"); undefined_fn();</script>'
        "</body></html>"
    )
    images, errors = load_in_browser(page.as_uri())
    assert images == [{"src": "figures/missing.png", "complete": True, "width": 0}]
    assert len(errors) == 3  # the failed image load, console.error, the uncaught ReferenceError
    assert any("missing.png" in e for e in errors)
    assert any("undefined_fn" in e for e in errors)
