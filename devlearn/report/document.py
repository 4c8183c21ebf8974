"""A report as a list of blocks, rendered to Markdown or to a self-contained HTML page
(figures are PNG files beside it, referenced by relative path)."""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field

import pandas as pd


@dataclass
class Heading:
    text: str
    level: int = 2


@dataclass
class Paragraph:
    text: str


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Table:
    frame: pd.DataFrame  # already formatted: every cell a string
    caption: str = ""


@dataclass
class Figure:
    src: str  # relative to the report file
    caption: str


@dataclass
class Document:
    title: str
    blocks: list = field(default_factory=list)

    def add(self, *blocks) -> None:
        self.blocks.extend(blocks)


def _md_cell(v) -> str:
    return str(v).replace("|", "\\|").replace("\n", " ")


def to_markdown(doc: Document) -> str:
    out = [f"# {doc.title}", ""]
    for b in doc.blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Paragraph):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {item}" for item in b.items] + [""]
        elif isinstance(b, Table):
            if b.caption:
                out += [f"*{b.caption}*", ""]
            cols = [str(c) for c in b.frame.columns]
            out.append("| " + " | ".join(_md_cell(c) for c in cols) + " |")
            out.append("|" + "|".join("---" for _ in cols) + "|")
            for row in b.frame.itertuples(index=False):
                out.append("| " + " | ".join(_md_cell(v) for v in row) + " |")
            out.append("")
        elif isinstance(b, Figure):
            out += [f"![{b.caption}]({b.src})", "", f"*{b.caption}*", ""]
    return "\n".join(out).rstrip() + "\n"


_CSS = """body{font-family:system-ui,sans-serif;max-width:70em;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .6em;
text-align:left}th{background:#f3f3f3}figure{margin:1em 0}img{max-width:100%}figcaption,caption{font-style:italic;
text-align:left;padding:.3em 0}code{background:#f5f5f5}"""


def _inline(text: str) -> str:
    """Escape text for HTML; Markdown's inline `code` becomes <code> and **bold** <strong> (a warning)."""
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text)))


def to_html(doc: Document) -> str:
    e = _inline
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">', f"<title>{e(doc.title)}</title>",
           f"<style>{_CSS}</style></head><body>", f"<h1>{e(doc.title)}</h1>"]
    for b in doc.blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{e(b.text)}</h{b.level}>")
        elif isinstance(b, Paragraph):
            out.append(f"<p>{e(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            rows = ["<table>"]
            if b.caption:
                rows.append(f"<caption>{e(b.caption)}</caption>")
            rows.append("<tr>" + "".join(f"<th>{e(str(c))}</th>" for c in b.frame.columns) + "</tr>")
            for row in b.frame.itertuples(index=False):
                rows.append("<tr>" + "".join(f"<td>{e(str(v))}</td>" for v in row) + "</tr>")
            rows.append("</table>")
            out.append("".join(rows))
        elif isinstance(b, Figure):
            out.append(f'<figure><img src="{e(b.src)}" alt="{e(b.caption)}"><figcaption>{e(b.caption)}</figcaption></figure>')
    out.append("</body></html>")
    return "\n".join(out) + "\n"


__all__ = ["Bullets", "Document", "Figure", "Heading", "Paragraph", "Table", "to_html", "to_markdown"]
