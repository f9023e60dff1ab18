"""
What a study shows: study.md (a table of every run) and its figures, from the rows alone.

A figure with ``x`` and ``y`` is a map (colour: the metric, on a log scale where it spans
decades; a contour at ``threshold``), one with ``x`` only a line; the best point (the smallest
value of the metric) is marked. Rows are first filtered by ``where`` ({swept name: value}); the
other axes and the repeats are summarised by their median, and the figure says so.
"""

from __future__ import annotations

import math
import os

import numpy as np

#: Columns every row has that are not swept values or metrics.
BOOKKEEPING = ('seed', 'run_key', 'status', 'error', 'version', 'git', 'wall_s', 'traceback',
               'case', 'controller', 'recording')


def write(study, rows: list, out: str) -> list:
    """Write study.md and the figures; return the files written."""
    paths = [_figure(study, rows, f, out, i) for i, f in enumerate(study.figures)]
    md = os.path.join(out, 'study.md')
    with open(md, 'w', encoding='utf-8') as f:
        f.write(markdown(study, rows, [os.path.basename(p) for p in paths if p]))
    return [md] + [p for p in paths if p]


def markdown(study, rows: list, figures=()) -> str:
    """Return study.md: what was swept, how many runs failed, one line per run."""
    axes = (['case'] if study.cases else []) + list(study.axes)
    given = {k for c in study.cases for k in c}
    metrics = list(study.metrics) or sorted(
        {k for r in rows for k, v in r.items()
         if k not in axes and k not in BOOKKEEPING and k not in given and isinstance(v, float)})
    failed = [r for r in rows if r.get('status') != 'ok']
    lines = [
        f'# Study of {os.path.basename(study.scenario)}',
        '',
        f'{len(rows)} runs ({study.loop} loop), {len(failed)} failed. Swept: '
        + (', '.join(f'`{a}` ({len(v)} values)' for a, v in study.axes.items()) or 'nothing')
        + (f'; {len(study.cases)} cases each' if study.cases else '')
        + (f'; {study.repeats} seeds each' if study.repeats > 1 else '') + '.',
        '',
    ]
    lines += [f'![{name}]({name})' for name in figures] + ([''] if figures else [])
    head = axes + ['seed', 'status'] + metrics + ['wall_s']
    lines += ['| ' + ' | '.join(head) + ' |', '|' + ' --- |' * len(head)]
    for r in rows:
        cells = [_cell(r.get(k)) for k in head]
        if r.get('status') != 'ok':
            cells[len(axes) + 1] = f'error: {r.get("error", "")}'.replace('|', '/')[:120]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def _cell(v) -> str:
    if v is None:
        return ''
    if isinstance(v, float):
        return f'{v:.3g}' if v == v else 'nan'
    return str(v)


def _figure(study, rows, fig, out, i):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    metric, x, y = fig['metric'], fig['x'], fig.get('y')
    where = fig.get('where') or {}
    ok = [r for r in rows if r.get('status') == 'ok' and r.get(metric) is not None
          and all(r.get(k) == v for k, v in where.items())]
    if not ok:
        return None
    fig_, ax = plt.subplots(figsize=(6.4, 4.8))
    xs = sorted({r[x] for r in ok})
    if y is None:
        med = [float(np.median([r[metric] for r in ok if r[x] == v])) for v in xs]
        ax.plot(xs, med, 'o-')
        b = int(np.nanargmin(med))
        ax.plot([xs[b]], [med[b]], '*', ms=14, color='tab:red', label=f'best: {xs[b]:g}')
        if _decades(med):
            ax.set_yscale('log')
        if 'threshold' in fig:
            ax.axhline(float(fig['threshold']), color='k', ls='--', lw=1, label='threshold')
        ax.set_ylabel(metric)
        ax.legend()
    else:
        _heatmap(ax, ok, metric, x, y, xs, fig, fig_)
    ax.set_xlabel(x)
    if _decades(xs) and min(xs) > 0:
        ax.set_xscale('log')
    others = [a for a in study.axes if a not in (x, y) and a not in where]
    note = f' (median over {", ".join(others)}{" and seeds" if study.repeats > 1 else ""})' \
        if others or study.repeats > 1 else ''
    ax.set_title(fig.get('title', f'{metric}{note}'), fontsize=9)
    path = os.path.join(out, f'figure_{i + 1}_{metric}.png')
    fig_.tight_layout()
    fig_.savefig(path, dpi=110)
    plt.close(fig_)
    return path


def _heatmap(ax, ok, metric, x, y, xs, fig, figure) -> None:
    from matplotlib.colors import LogNorm

    ys = sorted({r[y] for r in ok})
    Z = np.full((len(ys), len(xs)), np.nan)
    for j, vy in enumerate(ys):
        for i, vx in enumerate(xs):
            vals = [r[metric] for r in ok if r[x] == vx and r[y] == vy]
            if vals:
                Z[j, i] = float(np.median(vals))
    finite = Z[np.isfinite(Z)]
    log = finite.size and finite.min() > 0 and _decades(finite)
    X, Y = np.meshgrid(range(len(xs)), range(len(ys)))
    im = ax.pcolormesh(X, Y, Z, shading='nearest', cmap='viridis',
                       norm=LogNorm() if log else None)
    figure.colorbar(im, ax=ax, label=metric)
    ax.set_xticks(range(len(xs)), [f'{v:.3g}' for v in xs])
    ax.set_yticks(range(len(ys)), [f'{v:.3g}' for v in ys])
    for j, i in zip(*np.nonzero(np.isinf(Z))):  # never (e.g. the curve not reached)
        ax.text(i, j, 'never' if Z[j, i] > 0 else '-inf', ha='center', va='center', fontsize=8)
    ax.set_ylabel(y)
    if 'threshold' in fig and len(xs) > 1 and len(ys) > 1 and finite.size:
        t = float(fig['threshold'])
        if finite.min() < t < finite.max():
            ax.contour(X, Y, Z, levels=[t], colors='w', linewidths=1.5)
    if finite.size:
        j, i = np.unravel_index(np.nanargmin(Z), Z.shape)
        ax.plot([i], [j], '*', ms=14, color='tab:red')


def _decades(values) -> bool:
    v = np.abs(np.asarray([x for x in values if x is not None and math.isfinite(x)], float))
    v = v[v > 0]
    return v.size > 1 and v.max() / v.min() >= 100.0
