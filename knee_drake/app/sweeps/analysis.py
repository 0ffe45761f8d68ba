"""Analysis of a sweep's table: heat maps / lines for grids, histograms and sensitivity for
Monte Carlo, and the sweep summary (``sweep_summary.json``, ``summary.md``).
"""

from __future__ import annotations

import math
from pathlib import Path

from knee_drake.app.runs import _write_json
from knee_drake.app.sweeps.spec import PlotSpec, STATUS_COMPLETE, STATUS_FAILED, STATUS_PENDING, Sweep

# ---------------------------------------------------------------------------
# Analysis: heat maps / lines for grids, histograms + sensitivity for Monte Carlo
# ---------------------------------------------------------------------------


def _numeric(v):
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(float(v)):
        return float(v)
    return None


def metric_stats(values: list[float]) -> dict:
    """n, mean, std, min, 5/50/95th percentiles and max of a metric (its unit); None values skipped."""
    import numpy as np
    x = np.asarray([v for v in values if v is not None], dtype=float)
    if not len(x):
        return {"n": 0}
    q = np.percentile(x, [5, 50, 95])
    return {"n": int(len(x)), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
            "min": float(x.min()), "p05": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
            "max": float(x.max())}


def sensitivity(table: list[dict], params: list[str], metric_cols: list[str]) -> dict:
    """Sensitivity of each metric to the numeric parameters, complete cases only:

    - ``src``: standardized regression coefficients (least squares on z-scores) and the fit's
      ``r2``, when there are at least 2 (d + 1) cases for d varied parameters (else null: too few
      cases for a multiple regression). SRC² sums to R² for uncorrelated inputs.
    - ``spearman``: Spearman rank correlation of the metric with each parameter (any n >= 3).
    - ``ranking``: the parameters by |src| (or |spearman| when src is null); ``method`` says which.
    """
    import numpy as np
    from scipy.stats import spearmanr
    out = {}
    for m in metric_cols:
        rows = [r for r in table if r["status"] == STATUS_COMPLETE and _numeric(r.get(m)) is not None
                and all(_numeric(r.get(p)) is not None for p in params)]
        if len(rows) < 3:
            continue
        X = np.array([[_numeric(r[p]) for p in params] for r in rows], dtype=float)
        y = np.array([_numeric(r[m]) for r in rows], dtype=float)
        keep = [j for j in range(X.shape[1]) if X[:, j].std() > 0]
        entry = {"n": len(rows), "src": None, "r2": None, "spearman": {}, "method": None, "ranking": []}
        if not keep or y.std() == 0:
            entry["note"] = "metric does not vary" if keep else "no varied numeric parameter"
            out[m] = entry
            continue
        for j in keep:
            rho = spearmanr(X[:, j], y).statistic
            entry["spearman"][params[j]] = float(rho) if np.isfinite(rho) else 0.0
        if len(rows) >= 2 * (len(keep) + 1):
            Z = (X[:, keep] - X[:, keep].mean(0)) / X[:, keep].std(0)
            zy = (y - y.mean()) / y.std()
            A = np.column_stack([Z, np.ones(len(zy))])
            coef, *_ = np.linalg.lstsq(A, zy, rcond=None)
            entry["r2"] = 1.0 - float(np.sum((zy - A @ coef) ** 2) / np.sum(zy ** 2))
            entry["src"] = {params[j]: float(c) for j, c in zip(keep, coef[:-1])}
            entry["method"] = "src"
        else:
            entry["method"] = "spearman"
            entry["note"] = (f"{len(rows)} cases for {len(keep)} parameters: too few for a multiple "
                             f"regression (need {2 * (len(keep) + 1)}); ranked by Spearman correlation")
        measure = entry["src"] if entry["src"] is not None else entry["spearman"]
        entry["ranking"] = [k for k, _ in sorted(measure.items(), key=lambda kv: -abs(kv[1]))]
        out[m] = entry
    return out


def _label(name, unit):
    return f"{name} ({unit})" if unit and not name.endswith(f"_{unit}") else name


def _grid_cells(table, x, y, m):
    """Mean of metric ``m`` per (x, y) cell over the complete cases (other parameters averaged)."""
    import numpy as np
    xs = sorted({r[x] for r in table}, key=_sort_key)
    ys = sorted({r[y] for r in table}, key=_sort_key) if y else [None]
    Z = np.full((len(ys), len(xs)), np.nan)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            vals = [_numeric(r.get(m)) for r in table if r["status"] == STATUS_COMPLETE and r[x] == xv
                    and (y is None or r[y] == yv)]
            vals = [v for v in vals if v is not None]
            if vals:
                Z[i, j] = float(np.mean(vals))
    return xs, ys, Z


def _sort_key(v):
    n = _numeric(v)
    return (0, n, "") if n is not None else (1, 0.0, str(v))


def _fmt(v):
    n = _numeric(v)
    return f"{n:g}" if n is not None else str(v)


def analyse(sweep: Sweep, table: list[dict], out: Path, wall_time_s: float | None = None,
            executor: str = "", n_run: int = 0) -> tuple[dict, list[Path]]:
    """Write the figures, ``sweep_summary.json`` and ``sweep_summary.md``; return the summary."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    units = {q.name: q.unit for q in sweep.parameters}
    munits = {m.column: m.unit for m in sweep.metrics}
    mnames = {m.column: m.name for m in sweep.metrics}
    complete = [r for r in table if r["status"] == STATUS_COMPLETE]
    failed = [r for r in table if r["status"] == STATUS_FAILED]
    figs: list[Path] = []

    def save(fig, stem):
        p = out / f"{stem}.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs.append(p)

    # Grid plots: requested ones, else automatic (first two grid parameters, every metric).
    plots = list(sweep.plots)
    if not plots and sweep.grid:
        g = [q.name for q in sweep.grid]
        for m in sweep.metrics:
            if len(g) >= 2:
                plots.append(PlotSpec("heatmap", m.name, g[0], g[1]))
            plots.append(PlotSpec("line", m.name, g[0], g[1] if len(g) >= 2 else None))
    col_of = {m.name: m.column for m in sweep.metrics}
    grid_tables = {}
    if complete:
        for spec in plots:
            m = col_of[spec.metric]
            xs, ys, Z = _grid_cells(table, spec.x, spec.y, m)
            if not np.isfinite(Z).any():
                continue  # the metric is missing in every case (see metric_errors)
            if spec.kind == "heatmap":
                fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3, 0.9 * len(ys) + 2.2))
                im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
                ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
                for i in range(len(ys)):
                    for j in range(len(xs)):
                        if np.isfinite(Z[i, j]):
                            lo, hi = np.nanmin(Z), np.nanmax(Z)
                            light = hi > lo and (Z[i, j] - lo) / (hi - lo) > 0.6
                            ax.text(j, i, f"{Z[i, j]:.3g}", ha="center", va="center",
                                    color="k" if light else "w", fontsize=9)
                ax.set_xlabel(_label(spec.x, units.get(spec.x)))
                ax.set_ylabel(_label(spec.y, units.get(spec.y)))
                fig.colorbar(im, ax=ax, label=_label(spec.metric, munits.get(m)))
                ax.set_title(f"{sweep.name}: {spec.metric}")
                save(fig, f"heatmap_{spec.metric}_{spec.x}_{spec.y}")
                grid_tables[f"{spec.metric}|{spec.x}|{spec.y}"] = {
                    "metric": spec.metric, "x": spec.x, "y": spec.y, "x_values": xs, "y_values": ys,
                    "mean": [[None if not np.isfinite(v) else float(v) for v in row] for row in Z]}
            else:
                fig, ax = plt.subplots(figsize=(5.5, 3.8))
                xn = [_numeric(v) for v in xs]
                xplot = xn if all(v is not None for v in xn) else list(range(len(xs)))
                for i, yv in enumerate(ys):
                    ax.plot(xplot, Z[i], "o-", label=None if yv is None else f"{spec.y} = {_fmt(yv)}")
                if xplot is not xn:
                    ax.set_xticks(xplot, [_fmt(v) for v in xs])
                ax.set_xlabel(_label(spec.x, units.get(spec.x)))
                ax.set_ylabel(_label(spec.metric, munits.get(m)))
                if spec.y:
                    ax.legend(fontsize=8)
                ax.grid(alpha=0.3)
                ax.set_title(f"{sweep.name}: {spec.metric}")
                save(fig, f"line_{spec.metric}_{spec.x}" + (f"_{spec.y}" if spec.y else ""))

    # Distributions and sensitivity (Monte Carlo, or any sweep with enough cases).
    metric_cols = [m.column for m in sweep.metrics]
    stats = {c: {"name": mnames[c], "unit": munits[c], "path": next(m.path for m in sweep.metrics if m.column == c),
                 **metric_stats([_numeric(r.get(c)) for r in complete])} for c in metric_cols}
    pnames = [q.name for q in sweep.parameters]
    sens = sensitivity(table, pnames, metric_cols)
    if sweep.random.parameters and complete:
        n = len(metric_cols)
        ncol = min(3, n)
        nrow = math.ceil(n / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        for ax, c in zip(axes.flat, metric_cols):
            vals = [v for v in (_numeric(r.get(c)) for r in complete) if v is not None]
            if vals:
                ax.hist(vals, bins=min(20, max(5, len(vals) // 3)), color="tab:blue", alpha=0.8)
                ax.axvline(float(np.mean(vals)), color="k", lw=1)
            ax.set_xlabel(_label(mnames[c], munits[c]))
            ax.set_ylabel("cases")
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.suptitle(f"{sweep.name}: metric distributions ({len(complete)} cases)")
        fig.tight_layout()
        save(fig, "histograms")
        for c in metric_cols:
            e = sens.get(c) or {}
            if not e.get("ranking"):
                continue
            measure = e["src"] if e["method"] == "src" else e["spearman"]
            items = [(k, measure[k]) for k in e["ranking"][:15]][::-1]
            fig, ax = plt.subplots(figsize=(6, 0.32 * len(items) + 1.5))
            ax.barh([k for k, _ in items], [v for _, v in items],
                    color=["tab:red" if v > 0 else "tab:blue" for _, v in items])
            ax.axvline(0, color="k", lw=0.8)
            if e["method"] == "src":
                ax.set_xlabel("standardized regression coefficient")
                ax.set_title(f"{mnames[c]}: sensitivity (R² = {e['r2']:.2f}, n = {e['n']})", fontsize=10)
            else:
                ax.set_xlabel("Spearman rank correlation")
                ax.set_title(f"{mnames[c]}: sensitivity (n = {e['n']})", fontsize=10)
            fig.tight_layout()
            save(fig, f"tornado_{mnames[c]}")

    summary = {
        "name": sweep.name, "source": sweep.source, "base_scenario": str(sweep.scenario),
        "executor": executor, "cases": len(table), "complete": len(complete), "failed": len(failed),
        "pending": sum(1 for r in table if r["status"] == STATUS_PENDING),
        "resumed": sum(1 for r in complete if r.get("resumed")), "run_now": n_run,
        "wall_time_s": wall_time_s,
        "throughput_cases_per_min": (60.0 * n_run / wall_time_s) if wall_time_s and n_run else None,
        "parameters": {q.name: {"keys": q.keys, "unit": q.unit,
                                "kind": "grid" if q in sweep.grid else "zip" if q in sweep.zipped else "random",
                                **({"values": q.values} if q.values is not None else
                                   {"distribution": q.distribution, "low": q.low, "high": q.high,
                                    "mean": q.mean, "std": q.std})} for q in sweep.parameters},
        "random": {"samples": sweep.random.samples, "seed": sweep.random.seed, "method": sweep.random.method}
        if sweep.random.parameters else None,
        "metrics": stats,
        "sensitivity": sens,
        "grid": grid_tables,
        "failures": [{"case": r["case"], "case_id": r["case_id"], "error": r["error"]} for r in failed],
        "figures": [p.name for p in figs],
    }
    _write_json(out / "sweep_summary.json", summary)
    (out / "sweep_summary.md").write_text(_summary_md(summary), encoding="utf-8")
    return summary, figs


def _summary_md(s: dict) -> str:
    def f(v):
        return "" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
    lines = [f"# Sweep `{s['name']}`", "",
             f"- source: `{s['source']}`; base scenario: `{s['base_scenario']}`",
             f"- cases: {s['cases']} — complete {s['complete']} (resumed {s['resumed']}), failed "
             f"{s['failed']}, pending {s['pending']}",
             f"- executor: {s['executor']}; wall time {f(s['wall_time_s'])} s; "
             f"throughput {f(s['throughput_cases_per_min'])} cases/min", "",
             "## Parameters", "", "| name | kind | unit | values / distribution | keys |", "|---|---|---|---|---|"]
    for k, p in s["parameters"].items():
        vd = (", ".join(_fmt(v) for v in p["values"]) if "values" in p else
              f"uniform [{p['low']:g}, {p['high']:g}]" if p["distribution"] == "uniform" else
              f"normal({p['mean']:g}, {p['std']:g})")
        lines.append(f"| {k} | {p['kind']} | {p['unit']} | {vd} | {'<br>'.join(f'`{x}`' for x in p['keys'])} |")
    lines += ["", "## Metrics", "", "| metric | unit | n | mean | std | min | p05 | median | p95 | max |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for c, m in s["metrics"].items():
        lines.append(f"| {m['name']} (`{c}`) | {m['unit']} | {m['n']} | " + " | ".join(
            f(m.get(k)) for k in ("mean", "std", "min", "p05", "median", "p95", "max")) + " |")
    if s["grid"]:
        lines += ["", "## Grid (mean per cell)"]
        for g in s["grid"].values():
            lines += ["", f"**{g['metric']}**: rows {g['y']}, columns {g['x']}", "",
                      "| " + g["y"] + " \\ " + g["x"] + " | " + " | ".join(_fmt(v) for v in g["x_values"]) + " |",
                      "|---" * (len(g["x_values"]) + 1) + "|"]
            for yv, row in zip(g["y_values"], g["mean"]):
                lines.append(f"| {_fmt(yv)} | " + " | ".join(f(v) for v in row) + " |")
    if s["sensitivity"]:
        lines += ["", "## Sensitivity (ranked; SRC = standardized regression coefficient, "
                      "rho = Spearman rank correlation)", ""]
        for c, sv in s["sensitivity"].items():
            if not sv.get("ranking"):
                lines.append(f"- {c}: {sv.get('note', 'n/a')}")
                continue
            if sv["method"] == "src":
                top = ", ".join(f"{k} {sv['src'][k]:+.2f}" for k in sv["ranking"][:6])
                lines.append(f"- **{c}** (SRC, R² {sv['r2']:.2f}, n {sv['n']}): {top}")
            else:
                top = ", ".join(f"{k} {sv['spearman'][k]:+.2f}" for k in sv["ranking"][:6])
                lines.append(f"- **{c}** (rho, n {sv['n']}): {top}")
    if s["failures"]:
        lines += ["", "## Failed cases", ""]
        lines += [f"- case {r['case']} (`{r['case_id']}`): {r['error']}" for r in s["failures"]]
    if s["figures"]:
        lines += ["", "## Figures", ""] + [f"![{p}]({p})" for p in s["figures"]]
    return "\n".join(lines) + "\n"
