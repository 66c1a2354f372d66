"""Printable worksheets per tour step: the sheet and its answer key, two self-contained HTML pages.

The sheet holds the step's question with room to answer, what to load and look at, the charts the
step names (PNG images inline, rendered as ``ftsmc.write_png`` does: kaleido or a headless Chromium;
without either the sheet says so), the challenge and its pass criteria. The answer key is a file of
its own, so a printed sheet never carries the answer: the answer, the explanation (its numbers
answer the question) and the paper notes. :func:`worksheet_pdf` prints the sheet through Chromium.
"""

from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path

from markdown_it import MarkdownIt

from ftsmc.app.dashboard.tour.charts import figure_alt, figure_table, step_figures
from ftsmc.app.dashboard.tour.model import TourStep, fill
from ftsmc.app.dashboard.tour.notes import sections
from ftsmc.app.dashboard.tour.steps import STEPS
from ftsmc.app.figures import figure_png, html_pdf, no_png_renderer_message, png_backend

__all__ = ["answer_key_html", "worksheet_html", "worksheet_name", "worksheet_pdf"]

# html=True keeps the MathML our own texts were converted to (no user text goes in here).
_MD = MarkdownIt("commonmark", {"html": True}).enable("table")

_CSS = """
body { font: 11pt/1.45 Georgia, 'Times New Roman', serif; max-width: 46em; margin: 2em auto; color: #111; }
h1 { font-size: 16pt; margin-bottom: 0.2em; } h2 { font-size: 12.5pt; margin-top: 1.4em; border-bottom: 1px solid #999; }
.meta { color: #444; font-size: 10pt; } table { border-collapse: collapse; margin: 0.6em 0; }
td, th { border: 1px solid #999; padding: 2px 6px; font-size: 10pt; vertical-align: top; }
.lines { border-bottom: 1px solid #bbb; height: 2em; } .box { border: 1px solid #333; padding: 0.5em 0.8em; }
figure { margin: 0.8em 0; break-inside: avoid; } figure img { width: 100%; } figcaption { font-size: 10pt; color: #444; }
.missing { color: #8a4b00; font-size: 10pt; } math { font-size: 1.05em; }
@media print { body { margin: 0; max-width: none; } a { color: #111; text-decoration: none; } }
"""


def _md(text: str) -> str:
    return _MD.render(text)


def worksheet_name(step: TourStep, kind: str = "worksheet", ext: str = "html") -> str:
    """The download's file name: ``kind`` is "worksheet" or "answers", ``ext`` "html" or "pdf"."""
    return f"ftsmc-{kind}-{STEPS.index(step) + 1:02d}-{step.key}.{ext}"


def _page(title: str, body: str) -> str:
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head>"
            f"<body>{body}</body></html>\n")


def _figures(step: TourStep) -> str:
    """The step's charts as inline PNG images, or a line saying why they are not there."""
    figs = step_figures(step)
    if not figs:
        return ""
    out = ["<h2>The charts</h2>"]
    if png_backend() is None:
        out.append(f"<p class='missing'>The charts are not included: {html.escape(no_png_renderer_message())}.</p>")
        return "\n".join(out)
    with tempfile.TemporaryDirectory(prefix="ftsmc-sheet-") as tmp:
        for i, (caption, fig) in enumerate(figs):
            png = Path(tmp) / f"chart{i}.png"
            try:
                figure_png(fig, png, width=1000)
            except RuntimeError as exc:
                out.append(f"<p class='missing'>{html.escape(caption)}: not included ({html.escape(str(exc))}).</p>")
                continue
            uri = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
            # The alt text names the charts and curves, not their numbers: the sheet must not answer.
            alt = html.escape(html.unescape(figure_alt(caption, fig)), quote=True)
            out.append(f"<figure><img src='{uri}' alt='{alt}'>"
                       f"<figcaption>{html.escape(caption)} (step {STEPS.index(step) + 1}, as loaded).</figcaption></figure>")
    return "\n".join(out)


def worksheet_html(step: TourStep, *, figures: bool = True) -> str:
    """The worksheet of ``step``, without its answers (numbers computed as in the tour).

    ``figures=False`` leaves the charts out (no renderer is started).
    """
    facts = step.numbers()
    _, look = step.render(facts)
    question, _ = step.render_question(facts)
    k = STEPS.index(step) + 1
    over = ", ".join(step.overrides) or "none"
    load = (f"<p class='meta'>Load: preset <code>{html.escape(step.preset)}</code>, overrides "
            f"<code>{html.escape(over)}</code> (the dashboard's tour, step {k}; or "
            f"<code>ftsmc run {html.escape(step.preset)}</code> on the command line). "
            "The answer key is a separate file.</p>")
    parts = [f"<h1>Step {k} of {len(STEPS)}: {html.escape(step.title)}</h1>", load,
             "<h2>1. Predict first</h2>", _md(question),
             "<div class='lines'></div>" * 4,
             "<h2>2. Look</h2>", _md(look)]
    if step.versions:
        items = "".join(f"<li>{html.escape(v.label)}</li>" for v in step.versions)
        parts.append(f"<p>Versions to compare (the tour's menu):</p><ul>{items}</ul>")
    if figures:
        parts.append(_figures(step))
    if step.challenge is not None:
        ch = step.challenge
        crit = "".join(f"<li>☐ {html.escape(c.text())}</li>" for c in ch.criteria)
        keep = "".join(f"<li>keep {html.escape(n)} = {html.escape(str(v))}</li>" for n, v in ch.keep)
        parts.append("<h2>3. Challenge</h2><div class='box'>" + _md(fill(ch.task, facts)) +
                     f"<p>Pass criteria (run {html.escape(ch.label)}, checked by the app's <b>Check</b>):</p>"
                     f"<ul>{crit}{keep}</ul><p>Your gains:</p>" + "<div class='lines'></div>" * 3 + "</div>")
    return _page(f"ftsmc worksheet {k}: {step.title}", "\n".join(parts))


def answer_key_html(step: TourStep) -> str:
    """The answer key of ``step``'s worksheet: the question again, the answer, the explanation, the notes."""
    facts = step.numbers()
    text, _ = step.render(facts)
    question, answer = step.render_question(facts)
    k = STEPS.index(step) + 1
    parts = [f"<h1>Answer key, step {k} of {len(STEPS)}: {html.escape(step.title)}</h1>",
             "<h2>The question</h2>", _md(question),
             "<h2>Answer to the prediction</h2>", _md(answer), "<h2>Explanation</h2>", _md(text)]
    figs = step_figures(step)
    if figs:  # the text alternative of the sheet's charts: their numbers belong with the answers
        parts.append("<h2>The charts as tables</h2>" + "".join(_md(figure_table(cap, f)) for cap, f in figs))
    if step.notes:
        parts.append("<h2>Paper notes</h2>" + _md(sections(step.notes)))
    return _page(f"ftsmc answer key {k}: {step.title}", "\n".join(parts))


def worksheet_pdf(step: TourStep) -> bytes:
    """The worksheet printed to PDF by a headless Chromium (RuntimeError when there is none)."""
    return html_pdf(worksheet_html(step))
