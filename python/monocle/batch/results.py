"""A batch's results: results.csv, results.parquet and summary.html (a table per dataset and
config, the spread over seeds as box plots, links to every run's report.html)."""

from __future__ import annotations

import csv
import html
import io
import os
import pathlib
import statistics
from typing import Optional, Sequence

from .jobs import COLUMNS, write_atomic


def write_csv(path: pathlib.Path, rows: Sequence[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
    write_atomic(path, buf.getvalue())


def frame(rows: Sequence[dict]):
    """The rows as a pandas DataFrame, columns as in results.csv."""
    import pandas as pd

    return pd.DataFrame([{k: r.get(k) for k in COLUMNS} for r in rows], columns=COLUMNS)


def write_parquet(path: pathlib.Path, rows: Sequence[dict]) -> bool:
    """results.parquet (needs pandas and pyarrow: `pip install "monocle[batch]"`); False when
    they are missing."""
    try:
        df = frame(rows)
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    tmp = path.with_name(f".{path.name}.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)
    return True


def _fmt(x: Optional[float], digits: int = 4) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def _box(values: Sequence[float], lo: float, hi: float, width: int = 220, height: int = 22) -> str:
    """An inline SVG box plot of `values` on the axis [lo, hi]: whiskers at the extremes, the
    box over the quartiles, a bar at the median, and a dot per seed."""
    if not values:
        return ""
    span = (hi - lo) or 1.0

    def x(v: float) -> float:
        return 4 + (width - 8) * (v - lo) / span

    v = sorted(values)
    q1, med, q3 = (v[0], v[0], v[0]) if len(v) == 1 else (
        statistics.quantiles(v, n=4, method="inclusive")[0], statistics.median(v),
        statistics.quantiles(v, n=4, method="inclusive")[2])
    mid = height / 2
    parts = [
        f'<line x1="{x(v[0]):.1f}" y1="{mid}" x2="{x(v[-1]):.1f}" y2="{mid}" stroke="#555"/>',
        f'<rect x="{x(q1):.1f}" y="4" width="{max(x(q3) - x(q1), 1):.1f}" height="{height - 8}" fill="#9cc3e6" stroke="#2b6ca3"/>',
        f'<line x1="{x(med):.1f}" y1="3" x2="{x(med):.1f}" y2="{height - 3}" stroke="#c0392b" stroke-width="2"/>',
    ]
    parts += [f'<circle cx="{x(p):.1f}" cy="{mid}" r="2" fill="#222"/>' for p in v]
    return f'<svg width="{width}" height="{height}" role="img">{"".join(parts)}</svg>'


STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 2em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 2em; }
th, td { border-bottom: 1px solid #ddd; padding: 4px 10px; text-align: left; vertical-align: middle; }
th { background: #f4f4f4; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.failed { color: #b00; }
small { color: #666; }
"""


def write_summary(path: pathlib.Path, rows: Sequence[dict], title: str) -> None:
    """summary.html: per dataset, one row per config with the median over seeds of the ATE
    and the frame times, box plots of their spread, and links to each seed's report."""
    out = path.parent
    datasets = list(dict.fromkeys(r["dataset"] for r in rows))
    total, failed = len(rows), sum(r.get("status") != "ok" for r in rows)
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p>{total} jobs, {total - failed} finished, {failed} failed. "
            "ATE: Sim(3)-aligned RMSE over every frame. Box plots: the spread over seeds "
            "(whiskers at the extremes, box over the quartiles, red bar at the median), on "
            "one axis per dataset.</p>"]
    for ds in datasets:
        mine = [r for r in rows if r["dataset"] == ds]
        ates = [r["ate_sim3_m"] for r in mine if r.get("ate_sim3_m") is not None]
        mss = [r["ms_median"] for r in mine if r.get("ms_median") is not None]
        ate_axis = (min(ates), max(ates)) if ates else (0.0, 1.0)
        ms_axis = (min(mss), max(mss)) if mss else (0.0, 1.0)
        body.append(f"<h2>{html.escape(ds)}</h2><p><small>{html.escape(mine[0]['dataset_path'])}</small></p>")
        body.append("<table><tr><th>config</th><th>seeds</th><th>ATE (m), median</th>"
                    f"<th>ATE over seeds <small>{_fmt(ate_axis[0])}–{_fmt(ate_axis[1])} m</small></th>"
                    "<th>ms/frame, median</th>"
                    f"<th>ms/frame over seeds <small>{_fmt(ms_axis[0], 3)}–{_fmt(ms_axis[1], 3)}</small></th>"
                    "<th>runs</th></tr>")
        for config in dict.fromkeys(r["config"] for r in mine):
            group = sorted((r for r in mine if r["config"] == config), key=lambda r: r["seed"])
            ok = [r for r in group if r.get("status") == "ok"]
            a = [r["ate_sim3_m"] for r in ok if r.get("ate_sim3_m") is not None]
            m = [r["ms_median"] for r in ok if r.get("ms_median") is not None]
            links = []
            for r in group:
                if r.get("status") == "ok":
                    href = html.escape(os.path.join(r["run_dir"], "report.html"))
                    links.append(f'<a href="{href}">seed {r["seed"]}</a>')
                else:
                    links.append(f'<span class="failed" title="{html.escape(str(r.get("error")))}">'
                                 f'seed {r["seed"]} failed</span>')
            errors = "".join(
                f'<br><small class="failed">seed {r["seed"]}: {html.escape(str(r.get("error")))}</small>'
                for r in group if r.get("status") != "ok")
            body.append(
                f"<tr><td>{html.escape(config)}<br><small>{html.escape(group[0]['config_hash'])}</small>{errors}</td>"
                f'<td class="num">{len(ok)}/{len(group)}</td>'
                f'<td class="num">{_fmt(statistics.median(a)) if a else "–"}</td>'
                f"<td>{_box(a, *ate_axis)}</td>"
                f'<td class="num">{_fmt(statistics.median(m), 3) if m else "–"}</td>'
                f"<td>{_box(m, *ms_axis)}</td>"
                f"<td>{' · '.join(links)}</td></tr>")
        body.append("</table>")
    page = ("<!doctype html><html><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")
    write_atomic(out / path.name, page)
