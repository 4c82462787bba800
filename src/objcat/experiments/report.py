"""Experiment reports: Markdown and HTML from the same blocks, PNG plots with matplotlib.

A report is a list of typed blocks (heading, paragraph, table, rules, image), so both
formats come from one source without a Markdown parser. Plots use the Agg backend and
fixed sizes, so the same numbers give the same picture.
"""

from __future__ import annotations

import html
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from objcat.ilp import Theory
from objcat.ilp.theory import cover_line
from objcat.io.atomic import atomic_write_bytes, atomic_write_text


def _pyplot():
    """matplotlib's pyplot on the file-only Agg back end, imported when a plot is drawn
    (0.4 s: the CLI loads this module to list the experiments)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass
class Report:
    title: str
    blocks: list[tuple[str, object]] = field(default_factory=list)

    def heading(self, text: str) -> None:
        self.blocks.append(("heading", text))

    def text(self, text: str) -> None:
        self.blocks.append(("text", text))

    def table(self, rows: Sequence[Sequence], headers: Sequence[str]) -> None:
        self.blocks.append(("table", ([list(map(_cell, r)) for r in rows], list(headers))))

    def rules(self, theory: Theory) -> None:
        self.blocks.append(("code", rules_text(theory)))

    def image(self, file: str, caption: str) -> None:
        self.blocks.append(("image", (file, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, value in self.blocks:
            if kind == "heading":
                out += [f"## {value}", ""]
            elif kind == "text":
                out += [str(value), ""]
            elif kind == "table":
                rows, headers = value
                out += ["| " + " | ".join(headers) + " |",
                        "|" + "|".join(" --- " for _ in headers) + "|"]
                out += ["| " + " | ".join(r) + " |" for r in rows] + [""]
            elif kind == "code":
                out += ["```prolog", str(value).rstrip(), "```", ""]
            elif kind == "image":
                file, caption = value
                out += [f"![{caption}]({file})", "", f"*{caption}*", ""]
        return "\n".join(out)

    def html(self) -> str:
        esc = html.escape
        out = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
               f"<title>{esc(self.title)}</title>",
               "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}"
               "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 8px;"
               "text-align:right}pre{background:#f4f4f4;padding:8px;overflow-x:auto}"
               "</style></head><body>", f"<h1>{esc(self.title)}</h1>"]
        for kind, value in self.blocks:
            if kind == "heading":
                out.append(f"<h2>{esc(str(value))}</h2>")
            elif kind == "text":
                out.append(f"<p>{esc(str(value))}</p>")
            elif kind == "table":
                rows, headers = value
                out.append("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in headers)
                           + "</tr>")
                out += ["<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>"
                        for r in rows]
                out.append("</table>")
            elif kind == "code":
                out.append(f"<pre>{esc(str(value))}</pre>")
            elif kind == "image":
                file, caption = value
                out.append(f"<figure><img src='{esc(file)}' alt='{esc(caption)}' "
                           f"style='max-width:100%'><figcaption>{esc(caption)}</figcaption>"
                           "</figure>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"

    def write(self, out_dir: str | os.PathLike[str], name: str = "report") -> Path:
        """Write ``name.md`` and ``name.html`` (images are already in ``out_dir``)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / f"{name}.md", self.markdown())
        atomic_write_text(out / f"{name}.html", self.html())
        return out / f"{name}.md"


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "-" if np.isnan(value) else f"{value:.2f}"
    return str(value)


def pm(mean: float, std: float) -> str:
    """'97.61 +- 2.10' in percent ('-' when undefined)."""
    if np.isnan(mean):
        return "-"
    return f"{100 * mean:.2f} +- {100 * std:.2f}" if not np.isnan(std) else f"{100 * mean:.2f}"


def rules_text(theory: Theory) -> str:
    """A theory as the paper prints it: ALEPH's cover comment, then the clause."""
    lines = []
    for k, rule in enumerate(theory.rules, 1):
        lines += [f"% {cover_line(k, rule)}", rule.clause]
    return "\n".join(lines) if lines else f"% no rules for {theory.target[0]}"


def _save(fig, path: Path) -> None:
    import io
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    _pyplot().close(fig)
    atomic_write_bytes(path, buffer.getvalue())


def plot_metric(conditions: Mapping[str, Mapping[str, tuple[float, float]]], path: Path,
                ylabel: str = "accuracy (%)") -> Path:
    """Grouped bars: per class, one bar per condition, mean with a std error bar."""
    classes = list(dict.fromkeys(c for cond in conditions.values() for c in cond))
    width = 0.8 / max(len(conditions), 1)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    x = np.arange(len(classes))
    for k, (name, values) in enumerate(conditions.items()):
        means = [100 * values.get(c, (np.nan, 0))[0] for c in classes]
        stds = [100 * np.nan_to_num(values.get(c, (np.nan, 0))[1]) for c in classes]
        ax.bar(x + (k - (len(conditions) - 1) / 2) * width, means, width, yerr=stds,
               capsize=3, label=name)
    ax.set_xticks(x, classes)
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 105)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    _save(fig, path)
    return path


def plot_coverage(theories: Mapping[str, Theory], positives: Mapping[str, int],
                  path: Path) -> Path:
    """Per class, the share of its positives each rule covers (rules in learned order)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    classes = list(theories)
    for k, cls in enumerate(classes):
        total = max(positives.get(cls, 0), 1)
        theory = theories[cls]
        shares = [100 * (r.pos or 0) / total for r in theory.general_rules]
        singles = len(theory.rules) - len(shares)
        ax.bar(k + np.linspace(-0.35, 0.35, max(len(shares), 1))[:len(shares)], shares,
               0.7 / max(len(shares), 1), color=plt.cm.tab10(k % 10))
        ax.annotate(f"{len(shares)} rules\n+{singles} facts", (k, 101), ha="center",
                    va="bottom", fontsize=7)
    ax.set_xticks(range(len(classes)), classes)
    ax.set_ylabel("positives covered by the rule (%)")
    ax.set_ylim(0, 115)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    _save(fig, path)
    return path
