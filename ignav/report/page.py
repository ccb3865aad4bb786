"""The report page: one self-contained HTML file (inline CSS, a few lines of JS, base64 images).

Sections: what was read and skipped; the runs table (config differences, offline accuracy per path
type x difficulty, online Success / SPL / SoftSPL with 95% CIs and n), sortable and filterable in
the page; sweep plots; per-window-index accuracy; the failure taxonomy; rollout videos and
final-path maps. Nothing is loaded from the network.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import json
from pathlib import Path

from ignav.eval.tables import DIFFICULTIES, PATH_TYPES
from ignav.report import layouts, plots
from ignav.report.runs import (
    Discovery,
    Run,
    differing_keys,
    is_nan,
    media_by_agent,
    overall,
    row_config,
    swept_keys,
)

MIME = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4", ".webm": "video/webm"}
MAX_WINDOW_PLOTS = 24
MAX_TAXONOMY_BARS = 40

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.2em 2em;color:#222}
h1{font-size:1.5em;margin-bottom:.2em} h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
.meta{color:#555;font-size:.9em} .skipped{background:#fff4e5;border-left:4px solid #f0a020;padding:.4em 1em}
table{border-collapse:collapse;font-size:.82em} th,td{border:1px solid #ddd;padding:3px 6px;white-space:nowrap}
th{background:#f3f3f3;cursor:pointer;position:sticky;top:0} tr:nth-child(even){background:#fafafa}
td.num{text-align:right;font-variant-numeric:tabular-nums} .ci{color:#777;font-size:.9em}
.tablewrap{overflow:auto;max-height:70vh} #filter{margin:.5em 0;padding:3px 6px;width:24em}
.grid{display:flex;flex-wrap:wrap;gap:12px} figure{margin:0;max-width:100%}
figure img,figure video{max-width:100%;border:1px solid #ddd} figcaption{font-size:.8em;color:#555}
img.plot{max-width:100%} .kind-train{color:#1f77b4} .kind-evaluate{color:#2ca02c} .kind-study{color:#9467bd}
"""

JS = """
(function(){
  var table=document.getElementById('runs-table');
  if(table){
    var body=table.tBodies[0], heads=table.tHead.rows[table.tHead.rows.length-1].cells;
    Array.prototype.forEach.call(heads,function(th,i){
      th.title='click to sort'; th.addEventListener('click',function(){
        var asc=th.dataset.asc!=='1'; th.dataset.asc=asc?'1':'0';
        var rows=Array.prototype.slice.call(body.rows);
        rows.sort(function(a,b){
          var x=a.cells[i].dataset.v!==undefined?a.cells[i].dataset.v:a.cells[i].textContent;
          var y=b.cells[i].dataset.v!==undefined?b.cells[i].dataset.v:b.cells[i].textContent;
          var nx=parseFloat(x), ny=parseFloat(y);
          var c=(!isNaN(nx)&&!isNaN(ny))?nx-ny:String(x).localeCompare(String(y));
          return asc?c:-c;});
        rows.forEach(function(r){body.appendChild(r);});});});
    var f=document.getElementById('filter');
    f.addEventListener('input',function(){
      var terms=f.value.toLowerCase().split(/\\s+/).filter(Boolean), shown=0;
      Array.prototype.forEach.call(body.rows,function(r){
        var t=r.textContent.toLowerCase();
        var ok=terms.every(function(w){return t.indexOf(w)>=0;});
        r.style.display=ok?'':'none'; if(ok)shown++;});
      document.getElementById('shown').textContent=shown;});
  }
  var s=document.getElementById('report-status');
  s.dataset.ready='1'; s.dataset.errors=String(window.__reportErrors.length);
  s.textContent=window.__reportErrors.length?('page errors: '+window.__reportErrors.join('; ')):'';
})();
"""

# First in <head>: records script errors so a headless browser test can read them from the DOM.
ERROR_PROBE = (
    "window.__reportErrors=[];window.addEventListener('error',function(e){"
    "window.__reportErrors.push(String(e.message||e));});"
)


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _img(fig, alt: str) -> str:
    return (
        f'<img class="plot" alt="{_e(alt)}" src="{_data_uri(plots.png_bytes(fig), "image/png")}">'
    )


def _pct(x) -> str:
    return "–" if is_nan(x) else f"{100 * float(x):.1f}"


def _num_cell(value, text: str | None = None) -> str:
    v = "" if is_nan(value) else f' data-v="{float(value):.6g}"'
    return f'<td class="num"{v}>{text if text is not None else _pct(value)}</td>'


def _ci_cell(row: dict | None, metric: str) -> str:
    if row is None or metric not in row or is_nan(row.get(metric)):
        return '<td class="num">–</td>'
    lo, hi = row.get(f"{metric}_ci_low"), row.get(f"{metric}_ci_high")
    ci = f' <span class="ci">[{_pct(lo)}, {_pct(hi)}]</span>' if not is_nan(lo) else ""
    return _num_cell(row[metric], _pct(row[metric]) + ci)


def _cfg_text(value) -> str:
    return json.dumps(value, default=str) if isinstance(value, (list, dict)) else str(value)


def _seed_text(run: Run, agent: str | None) -> str:
    """Training seed of a train run; rollout seed (and the agent's training seed) of an evaluation."""
    if run.kind == "train":
        return str(run.config.get("seed", "–"))
    if run.kind != "evaluate":
        return "–"
    rollout = run.extra.get("seed", run.config.get("seed", "–"))
    trained = run.agent_config.get(agent or "", {}).get("train.seed")
    return f"rollouts {rollout}" + (f", trained {trained}" if trained is not None else "")


def table_rows(runs: list[Run]) -> list[tuple[Run, str | None]]:
    """(run, agent) rows: one per train run / offline file, one per agent of an evaluate result."""
    out: list[tuple[Run, str | None]] = []
    for r in runs:
        if r.online:
            out += [(r, agent) for agent in r.online]
        elif r.offline is not None or r.windows is not None:
            out.append((r, None))
    return out


def runs_table(runs: list[Run]) -> str:
    """The runs table: config differences, offline accuracy cells, online metrics with CIs and n."""
    rows = table_rows(runs)
    configs = [row_config(r, a) for r, a in rows]
    diff = differing_keys(configs)
    cats = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES]
    head1 = ['<th colspan="6"></th>']
    if diff:
        head1.append(f'<th colspan="{len(diff)}">config (what differs)</th>')
    head1 += [f'<th colspan="{len(cats) + 1}">offline action accuracy (%)</th>',
              '<th colspan="4">online, overall (%, 95% bootstrap CI)</th>']  # fmt: skip
    head2 = ["run", "kind", "agent", "encoder", "dataset", "seed", *diff]
    head2 += [f"{p[0].upper()}-{d}" for p, d in cats] + ["all", "Succ", "SPL", "SoftSPL", "n"]
    body = []
    for run, agent in rows:
        cfg = row_config(run, agent)
        cells = [
            f'<td title="{_e(run.path)}">{_e(run.name)}</td>',
            f'<td class="kind-{run.kind}">{run.kind}</td>',
            f"<td>{_e(agent or '')}</td>",
            f"<td>{_e(run.encoder(agent))}</td>",
            f"<td>{_e(run.dataset or '–')}</td>",
            f"<td>{_e(_seed_text(run, agent))}</td>",
        ]
        cells += [f"<td>{_e(_cfg_text(cfg.get(k, '–')))}</td>" for k in diff]
        acc = {(r["path_type"], r["difficulty"]): r["accuracy"] for r in run.offline or []}
        cells += [_num_cell(acc.get(c)) for c in cats] + [_num_cell(acc.get(("all", "all")))]
        o = overall(run.online[agent]) if agent else None
        cells += [_ci_cell(o, m) for m in ("success", "spl", "soft_spl")]
        n = o.get("n") if o else None
        cells.append(_num_cell(n, "–" if n is None else str(int(n))))
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (
        f'<input id="filter" placeholder="filter rows (words, all must match)"> '
        f'<span class="meta"><span id="shown">{len(body)}</span> of {len(body)} rows; '
        "click a column to sort; CIs are 95% percentile bootstrap over episodes</span>"
        '<div class="tablewrap"><table id="runs-table"><thead>'
        f"<tr>{''.join(head1)}</tr><tr>{''.join(f'<th>{_e(h)}</th>' for h in head2)}</tr>"
        f"</thead><tbody>{''.join(body)}</tbody></table></div>"
    )


def sweep_groups(runs: list[Run]) -> list[tuple[str, list[Run], list[str]]]:
    """(title, runs, swept keys) per sweep: multirun groups, study sweeps, or all ungrouped runs."""
    groups: dict[str, list[Run]] = {}
    loose: dict[str, list[Run]] = {}
    for r in runs:
        if r.group:
            groups.setdefault(r.group, []).append(r)
        elif r.kind != "study":
            loose.setdefault(r.kind, []).append(r)
    out = []
    for title, members in [*groups.items(), *((f"all {k} runs", m) for k, m in loose.items())]:
        keys = swept_keys(members)
        if keys:
            out.append((_group_title(title), members, keys))
    return out


def _group_title(group: str) -> str:
    """A sweep directory relative to the working directory (else its last two parts)."""
    p = Path(group)
    if not p.is_absolute():
        return group
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return str(Path(*p.parts[-2:]))


def _section(title: str, body: str, anchor: str) -> str:
    return f'<h2 id="{anchor}">{_e(title)}</h2>\n{body}\n'


def _media_html(runs: list[Run], max_media: int, max_bytes: int, notes: list[str]) -> str:
    blocks = []
    for run in runs:
        items = []
        for kind, files in (("video", run.videos), ("path", run.path_maps)):
            for agent, agent_files in media_by_agent(run, files).items():
                for p in agent_files[:max_media]:
                    size = p.stat().st_size
                    if size > max_bytes:
                        notes.append(f"{p}: {size / 1e6:.1f} MB, over --max-media-mb; not embedded")
                        continue
                    items.append(_media_item(p, kind))
                if len(agent_files) > max_media:
                    notes.append(
                        f"{run.path}: {len(agent_files) - max_media} more {kind} files of {agent} "
                        f"not embedded (--max-media {max_media})"
                    )
        if items:
            blocks.append(f"<h3>{_e(run.name)}</h3><div class='grid'>{''.join(items)}</div>")
    return "".join(blocks)


def _media_item(p: Path, kind: str) -> str:
    uri = _data_uri(p.read_bytes(), MIME.get(p.suffix.lower(), "image/png"))
    if p.suffix.lower() in (".mp4", ".webm"):
        tag = f'<video src="{uri}" controls loop muted></video>'
    else:
        tag = f'<img alt="{_e(p.name)}" src="{uri}">'
    width = 280 if kind == "video" else 520
    return (
        f'<figure style="width:{width}px">{tag}<figcaption>{_e(kind)}: {_e(p.stem)}</figcaption>'
        "</figure>"
    )


def _plain_table(cols: list, data: list) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in cols)
    body = "".join(
        "<tr>"
        + "".join(f'<td class="num">{_e("–" if v is None else v)}</td>' for v in row)
        + "</tr>"
        for row in data
    )
    return f"<div class='tablewrap'><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"


def _md_table(md: str) -> str:
    """A Markdown pipe table (and its other lines) as HTML."""
    out, rows = [], []
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
            continue
        if rows:
            out.append(_cells_table(rows))
            rows = []
        if line.strip() and not line.startswith("#"):
            out.append(f"<p>{_e(line)}</p>")
    if rows:
        out.append(_cells_table(rows))
    return "".join(out)


def _cells_table(rows: list[list[str]]) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def build_html(
    found: Discovery,
    inputs,
    title: str = "ignav report",
    max_media: int = 2,
    max_media_mb: float = 8.0,
) -> str:
    """The whole page for the discovered runs."""
    runs = found.runs
    notes: list[str] = []
    parts = []
    # Runs table
    parts.append(_section("Runs", runs_table(runs), "runs"))
    online = {
        f"{r.name} · {a}": rows
        for r in runs
        for a, rows in (r.online or {}).items()
        if len(rows) > 1  # per-category rows (a sweep CSV holds overall figures only)
    }
    if online:
        cols, data = layouts.table2(online, "run · agent")
        parts.append(
            _section("Online Success / SPL (%) per path type × difficulty", _plain_table(cols, data),
                     "table2")
        )  # fmt: skip
    # Sweeps
    sweep_html = []
    for gtitle, members, keys in sweep_groups(runs):
        fig = plots.sweep_figure(members, keys, f"{gtitle}: swept {', '.join(keys)}")
        sweep_html.append(f"<figure>{_img(fig, 'sweep ' + gtitle)}</figure>")
    if sweep_html:
        parts.append(_section("Sweeps", "".join(sweep_html), "sweeps"))
    # Window plots
    win = [r for r in runs if r.windows]
    if win:
        figs = [
            f"<figure>{_img(plots.window_figure(r.windows, r.name), 'window ' + r.name)}</figure>"
            for r in win[:MAX_WINDOW_PLOTS]
        ]
        if len(win) > MAX_WINDOW_PLOTS:
            notes.append(f"{len(win) - MAX_WINDOW_PLOTS} more per-window plots not drawn")
        parts.append(_section("Offline accuracy per window index", "".join(figs), "windows"))
    # Taxonomy
    bars = [
        (f"{r.name} · {agent}", plots.taxonomy_counts(rows))
        for r in runs
        for agent, rows in (r.online or {}).items()
        if any(k.startswith("fail_") for k in (overall(rows) or {}))
    ]
    if bars:
        if len(bars) > MAX_TAXONOMY_BARS:
            notes.append(f"{len(bars) - MAX_TAXONOMY_BARS} more taxonomy bars not drawn")
        fig = plots.taxonomy_figure(bars[:MAX_TAXONOMY_BARS])
        parts.append(_section("Failure taxonomy", _img(fig, "failure taxonomy"), "taxonomy"))
    # Confusion matrices
    conf = [r for r in runs if r.confusion_md]
    if conf:
        body = "".join(
            f"<h3>{_e(r.name)}</h3>{_md_table(r.confusion_md)}" for r in conf[:MAX_WINDOW_PLOTS]
        )
        parts.append(_section("Action confusion (offline test)", body, "confusion"))
    # Media
    media = _media_html(runs, max_media, int(max_media_mb * 1e6), notes)
    if media:
        parts.append(_section("Rollouts and final paths", media, "media"))

    skipped = found.skipped
    counts = {k: sum(r.kind == k for r in runs) for k in ("train", "evaluate", "study")}
    meta = (
        f"generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC from "
        f"{', '.join(_e(i) for i in inputs)} · dataset {_e(found.dataset or 'unknown')} · "
        f"{counts['train']} train, {counts['evaluate']} evaluate, {counts['study']} study results"
    )
    skipped_html = (
        '<div class="skipped"><b>skipped</b><ul>'
        + "".join(f"<li>{_e(s)}</li>" for s in skipped)
        + "</ul></div>"
        if skipped
        else ""
    )
    notes_html = (
        "<h2>Notes</h2><ul class='meta'>" + "".join(f"<li>{_e(s)}</li>" for s in notes) + "</ul>"
        if notes
        else ""
    )
    nav = " · ".join(
        f'<a href="#{a}">{t}</a>'
        for a, t in (("runs", "runs"), ("table2", "online per category"), ("sweeps", "sweeps"), ("windows", "windows"),
                     ("taxonomy", "taxonomy"), ("confusion", "confusion"), ("media", "rollouts"))
        if f'id="{a}"' in "".join(parts)
    )  # fmt: skip
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<script>{ERROR_PROBE}</script><title>{_e(title)}</title><style>{CSS}</style></head>"
        f"<body><h1>{_e(title)}</h1><div class='meta'>{meta}</div><div class='meta'>{nav}</div>"
        f"<div id='report-status'></div>{skipped_html}{''.join(parts)}"
        f"{notes_html}<script>{JS}</script></body></html>\n"
    )


def write_report(found: Discovery, inputs, output, **kwargs) -> Path:
    """Build the page and write it atomically to `output`."""
    from ignav.io import atomic_file

    out = Path(output)
    page = build_html(found, inputs, **kwargs)
    with atomic_file(out) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return out
