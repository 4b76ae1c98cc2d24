"""``heli2dof sweep-report DIR``: summary.md and figures of a sweep folder.

* the share of runs in which each claim C1-C3 holds (:func:`heli2dof.analysis.study.claims`; C1 is
  "meets the constraint"), per controller, overall and against each varied key, with the
  number of runs and 95 % Wilson score intervals. A run whose verdict is ``undecided``
  (or that could not start) counts as not meeting the claim;
* error distributions (empirical CDFs) per controller;
* the worst run found per controller, with the ``heli2dof run ... --set ...`` command that
  reproduces it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

import numpy as np

from ..analysis.sweep import AXES, CLAIMS, SweepError, load_table, run_command
from ..analysis.sweep_store import read_json
from ..storage import write_text

#: Quantile bins for a continuous (uniform/normal) key.
BINS = 4
Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n`` (``(0, 1)`` for ``n = 0``)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == n else min(1.0, centre + half))


def share(mask: np.ndarray) -> dict:
    """``{"k", "n", "p", "lo", "hi"}`` of a boolean array."""
    n, k = int(mask.size), int(mask.sum())
    lo, hi = wilson(k, n)
    return {"k": k, "n": n, "p": k / n if n else float("nan"), "lo": lo, "hi": hi}


def fmt_share(s: dict) -> str:
    """A :func:`share` as ``"p % [lo, hi]"`` (whole percent, the Wilson interval in brackets); ``n/a``
    without runs."""
    if not s["n"]:
        return "n/a"
    return f"{100 * s['p']:.0f} % [{100 * s['lo']:.0f}, {100 * s['hi']:.0f}]"


def load(out: str | Path) -> tuple[dict, dict, dict]:
    """``(spec json, manifest, columns)`` of a sweep folder; columns as numpy arrays."""
    out = Path(out)
    if not (out / "manifest.json").is_file() or not (out / "spec.json").is_file():
        raise SweepError(f"{out}: not a sweep folder (no manifest.json / spec.json); run 'heli2dof sweep' first")
    spec = read_json(out / "spec.json", "the sweep's resolved spec")
    man = read_json(out / "manifest.json", "the sweep's manifest")
    t = load_table(out)  # every file verified: a damaged one is an error naming it
    if t is None or t.num_rows == 0:
        raise SweepError(f"{out}: holds no runs yet")
    if man.get("state") == "complete" and t.num_rows != man.get("n_runs"):
        raise SweepError(f"{out}: the manifest says the sweep is complete with {man.get('n_runs')} runs, but the "
                         f"store holds {t.num_rows}: files are missing; run 'heli2dof sweep SPEC --out {out}' again "
                         "to rerun the missing runs")
    cols = {}
    for name in t.column_names:
        c = t.column(name)
        import pyarrow as pa

        if pa.types.is_floating(c.type):
            cols[name] = c.to_numpy(zero_copy_only=False).astype(float)
        elif pa.types.is_integer(c.type):
            v = c.to_pylist()
            cols[name] = (np.asarray(v, dtype=np.int64) if None not in v
                          else np.asarray([np.nan if x is None else x for x in v], dtype=float))
        else:
            cols[name] = np.asarray(c.to_pylist(), dtype=object)
    if "status" in cols:  # a store written before the statuses were renamed: read with today's names
        from ..sim.simulate import status_name

        cols["status"] = np.asarray([status_name(x) if isinstance(x, str) else x for x in cols["status"]], dtype=object)
    return spec, man, cols


def varied_columns(spec: dict, cols: dict) -> list[tuple[str, str, str]]:
    """``(column, key, kind)`` of every varied quantity: the [scale] axes, then the [vary] keys."""
    out = [(k, k, "grid") for k in spec["scale"]]
    for d in spec["vary"]:
        kind = next(k for k in ("uniform", "normal", "grid", "list") if k in d)
        if d["key"] in cols:
            out.append((d["key"], d["key"], kind))
        else:
            out += [(f"{d['key']}_{a}", d["key"], kind) for a in AXES if f"{d['key']}_{a}" in cols]
    return out


def run_overrides(spec: dict, cols: dict, i: int) -> dict:
    """The drawn/grid values of row ``i`` as scenario overrides (pairs from their two columns)."""
    over = {}
    vary = list(spec["vary"]) + ([{"key": "seed", "grid": [0]}] if spec.get("noise_seed") else [])
    for d in vary:
        k = d["key"]
        if k in cols:
            v = cols[k][i]
            over[k] = v.item() if isinstance(v, np.generic) else v
            if isinstance(over[k], float) and all(isinstance(x, int) and not isinstance(x, bool)
                                                  for x in d.get("grid", d.get("list", [0.5]))):
                over[k] = int(over[k])
        else:
            over[k] = [float(cols[f"{k}_{a}"][i]) for a in AXES]
    return over


def _bins(values: np.ndarray, kind: str) -> list[tuple[str, np.ndarray]]:
    """Groups of rows: one per distinct value of a grid/list key, quantile bins of a random one."""
    if kind in ("grid", "list") or len(set(values.tolist())) <= BINS:
        out = []
        for v in sorted(set(values.tolist()), key=lambda x: (str(type(x)), x)):
            out.append((fmt_value(v), values == v))
        return out
    v = values.astype(float)
    edges = np.quantile(v, np.linspace(0, 1, BINS + 1))
    out = []
    for j in range(BINS):
        lo, hi = edges[j], edges[j + 1]
        m = (v >= lo) & ((v <= hi) if j == BINS - 1 else (v < hi))
        out.append((f"[{lo:.4g}, {hi:.4g}{']' if j == BINS - 1 else ')'}", m))
    return out


def fmt_value(v) -> str:
    """A key's value as a table label: a float to 4 significant digits, anything else as ``str``."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _max_axes(cols: dict, name: str) -> np.ndarray:
    a, b = cols[f"{name}_pitch"], cols[f"{name}_yaw"]
    with np.errstate(invalid="ignore"):
        return np.fmax(a, b)


def severity(cols: dict, i: int) -> tuple:
    """Sort key of how bad row ``i`` is: fails C1, then worst violation, then the final error."""
    c1 = cols["C1"][i] != "holds"
    wv = cols["worst_violation"][i]
    fe = _max_axes(cols, "final_max_abs_error")[i]
    return (c1, 0.0 if np.isnan(wv) else wv, -math.inf if np.isnan(fe) else fe)


def _holds(cols: dict, claim: str, mask: np.ndarray) -> np.ndarray:
    """Holds or not, over the runs of ``mask`` to which the claim applies (verdict not ``n/a``)."""
    v = cols[claim][mask]
    return v[v != "n/a"] == "holds"


def _all_hold(cols: dict, mask: np.ndarray) -> np.ndarray:
    """Every claim of C1-C3 that applies holds (runs where none applies are left out)."""
    v = np.column_stack([cols[c][mask] for c in CLAIMS])
    applies = v != "n/a"
    ok = np.all((v == "holds") | ~applies, axis=1)
    return ok[applies.any(axis=1)]


def summarise(out: str | Path) -> dict:
    """Everything the report prints, as a dictionary (also used by docs/ROBUSTNESS.md)."""
    spec, man, cols = load(out)
    ctrls = spec["controllers"]
    n = cols["run"].size
    res = {"spec": spec, "manifest": man, "n_rows": n, "complete": n == man["n_runs"], "controllers": ctrls,
           "overall": {}, "by_key": [], "worst": {}, "statuses": {}}
    for c in ctrls:
        m = cols["controller"] == c
        res["overall"][c] = {**{k: share(_holds(cols, k, m)) for k in CLAIMS}, "all": share(_all_hold(cols, m)),
                             # a run that stopped (any status but completed) failed to carry on
                             "completed": share(cols["status"][m] == "completed"),
                             "statuses_n": int(m.sum()),
                             "statuses": {s: int(((cols["status"] == s) & m).sum())
                                          for s in sorted(set(cols["status"][m].tolist()))}}
        idx = np.flatnonzero(m)
        worst = max(idx, key=lambda i: severity(cols, int(i)))
        over = run_overrides(spec, cols, int(worst))
        res["worst"][c] = {"row": int(worst), "run": int(cols["run"][worst]), "point": int(cols["point"][worst]),
                           "sample": int(cols["sample"][worst]), "status": cols["status"][worst],
                           "claims": {k: cols[k][worst] for k in CLAIMS},
                           "worst_violation": float(cols["worst_violation"][worst]),  # NaN: no step in [T_x, T_y)
                           "final_max_abs_error": float(_max_axes(cols, "final_max_abs_error")[worst]),
                           "overrides": over,
                           "command": run_command(spec["scenario"], spec["set"], spec["controller_keys"][c], over,
                                                  spec.get("controller_paths", {}).get(c))}
    for col, key, kind in varied_columns(spec, cols):
        entry = {"column": col, "key": key, "kind": kind, "rows": []}
        for label, bm in _bins(cols[col], kind):
            for c in ctrls:
                m = bm & (cols["controller"] == c)
                entry["rows"].append({"bin": label, "controller": c, "n": int(m.sum()),
                                      **{k: share(_holds(cols, k, m)) for k in CLAIMS},
                                      "all": share(_all_hold(cols, m))})
        res["by_key"].append(entry)
    res["cols"] = cols
    return res


def _save(fig, path: Path, dpi: int = 80) -> Path:
    from ..storage import save_figure

    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, path.suffix.lstrip("."), dpi=dpi, bbox_inches="tight")
    return path


def plot_cdfs(s: dict, path: Path) -> Path:
    """Empirical CDFs of the errors per controller."""
    import matplotlib.pyplot as plt

    cols = s["cols"]
    panels = [("max |e1| in [T_x, T_y), rad", _max_axes(cols, "max_abs_error_constrained")),
              ("max |e1|, last 5 s, rad", _max_axes(cols, "final_max_abs_error")),
              ("IAE, pitch + yaw, rad s", cols["iae_pitch"] + cols["iae_yaw"]),
              ("worst violation in [T_x, T_y), rad", cols["worst_violation"])]
    panels = [(t, v) for t, v in panels if np.isfinite(v).any()]
    fig, axs = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.2), squeeze=False)
    for ax, (title, v) in zip(axs[0], panels):
        for c in s["controllers"]:
            x = np.sort(v[(cols["controller"] == c) & np.isfinite(v)])
            if x.size:
                ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=f"{c} (n = {x.size})")
        pos = v[np.isfinite(v)]
        if pos.size and (pos > 0).all() and pos.max() / pos.min() > 100:
            ax.set_xscale("log")
        elif pos.size and (pos >= 0).all() and (pos > 0).any():
            ax.set_xscale("symlog", linthresh=max(float(pos[pos > 0].min()), 1e-6))
        ax.set_xlabel(title)
        ax.set_ylabel("share of runs")
        ax.grid(alpha=0.3)
    axs[0][0].legend(fontsize=7)
    fig.tight_layout()
    p = _save(fig, path)
    plt.close(fig)
    return p


def plot_key(s: dict, entry: dict, path: Path) -> Path:
    """Share of runs meeting C1, C2, C3 against one varied key, per controller, with Wilson intervals."""
    import matplotlib.pyplot as plt

    bins = list(dict.fromkeys(r["bin"] for r in entry["rows"]))
    fig, axs = plt.subplots(1, 3, figsize=(12, 3.2), sharey=True)
    x = np.arange(len(bins))
    for ax, claim in zip(axs, CLAIMS):
        for j, c in enumerate(s["controllers"]):
            rows = [r for r in entry["rows"] if r["controller"] == c]
            p = np.array([r[claim]["p"] for r in rows])
            lo = np.array([r[claim]["lo"] for r in rows])
            hi = np.array([r[claim]["hi"] for r in rows])
            off = (j - (len(s["controllers"]) - 1) / 2) * 0.06
            ax.errorbar(x + off, 100 * p, yerr=[100 * (p - lo), 100 * (hi - p)], marker="o", capsize=3, label=c)
        ax.set_xticks(x, bins, rotation=30 if max(len(b) for b in bins) > 6 else 0, fontsize=7)
        ax.set_title(f"{claim} holds")
        ax.set_xlabel(entry["column"])
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("share of runs, % (95 % Wilson)")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    p = _save(fig, path)
    plt.close(fig)
    return p


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text)


def report(sweep_dir: str | Path, out: str | Path | None = None, figures_for: Iterable[str] | None = None) -> Path:
    """Write ``summary.md`` and ``figures/*.png`` for the sweep in ``sweep_dir``; returns summary.md.

    ``figures_for`` limits the claims-against-key figures to those columns (default: every varied key;
    the tables cover every key regardless).
    """
    sweep_dir = Path(sweep_dir)
    out = Path(out) if out is not None else sweep_dir
    s = summarise(sweep_dir)
    fig_dir = out / "figures"
    cdf = plot_cdfs(s, fig_dir / "error_cdf.png")
    wanted = None if figures_for is None else set(figures_for)
    key_figs = [plot_key(s, e, fig_dir / f"claims_vs_{_slug(e['column'])}.png").relative_to(out)
                if wanted is None or e["column"] in wanted else None for e in s["by_key"]]
    text = render(s, {"cdf": cdf.relative_to(out), "keys": key_figs})
    path = out / "summary.md"
    write_text(path, text)
    return path


def overall_table(s: dict) -> list[str]:
    """The Markdown lines of the overall table of :func:`summarise`'s ``s``: per controller the runs,
    the completed share, the shares of C1, C2, C3 and of all of them holding, and the statuses."""
    lines = ["| controller | runs | completed | C1 holds (meets the constraint) | C2 holds | C3 holds | "
             "C1-C3 (that apply) all hold | statuses |",
             "|---|---|---|---|---|---|---|---|"]
    for c in s["controllers"]:
        o = s["overall"][c]
        st = ", ".join(f"{k} {v}" for k, v in o["statuses"].items())
        lines.append(f"| {c} | {o['statuses_n']} | {fmt_share(o['completed'])} | {fmt_share(o['C1'])} "
                     f"| {fmt_share(o['C2'])} | {fmt_share(o['C3'])} | {fmt_share(o['all'])} | {st} |")
    return lines


def key_table(entry: dict) -> list[str]:
    """The Markdown lines of the table against one varied key (an entry of ``s["by_key"]``): per bin
    and controller the runs and the shares of C1, C2, C3 and of all of them holding."""
    lines = [f"| {entry['column']} | controller | runs | C1 holds | C2 holds | C3 holds | C1-C3 all |",
             "|---|---|---|---|---|---|---|"]
    for r in entry["rows"]:
        lines.append(f"| {r['bin']} | {r['controller']} | {r['n']} | {fmt_share(r['C1'])} | {fmt_share(r['C2'])} "
                     f"| {fmt_share(r['C3'])} | {fmt_share(r['all'])} |")
    return lines


def _worst_text(v: float) -> str:
    if math.isnan(v):
        return "no step in [T_x, T_y) (stopped before it, or no constrained period)"
    return f"worst violation in [T_x, T_y) {v:.4g} rad"


def render(s: dict, figs: dict) -> str:
    """The text of summary.md for :func:`summarise`'s ``s``: the sweep, its fixed and varied keys,
    the overall table, a table (and figure) against each varied key, the error CDFs, the worst run
    per controller with its command, and the claim rules.

    ``figs`` gives the figures' paths as the Markdown links them: ``"cdf"`` the CDF figure and
    ``"keys"`` one per entry of ``s["by_key"]`` (None: no figure for that key)."""
    spec, man = s["spec"], s["manifest"]
    from ..analysis.study import RULES

    lines = [f"# Sweep report: {Path(man['spec_file']).name}", ""]
    if spec.get("description"):
        lines += [spec["description"], ""]
    g = man["grid_points"]
    lines += [f"Scenario `{spec['scenario']}`, controllers {', '.join(f'`{c}`' for c in s['controllers'])}, "
              f"{g} grid point(s) x {spec['samples']} sample(s) x {len(s['controllers'])} controller(s) = "
              f"{man['n_runs']} runs, seed {spec['seed']}. "
              + ("All runs are stored." if s["complete"] else
                 f"**Incomplete: {s['n_rows']} of {man['n_runs']} runs stored** (rerun the sweep to resume)."), ""]
    if spec["set"]:
        lines += ["Fixed overrides: " + ", ".join(f"`{k} = {v}`" for k, v in spec["set"].items()) + ".", ""]
    if spec["vary"] or spec["scale"]:
        lines += ["Varied:", ""]
        for k, v in spec["scale"].items():
            lines.append(f"- scale axis `{k}` (grid): {v}")
        for d in spec["vary"]:
            kind = next(k for k in ("uniform", "normal", "grid", "list") if k in d)
            lines.append(f"- `{d['key']}`: {kind} {d[kind]}" + (f", times `{d['scale']}`" if d.get("scale") else ""))
        lines.append("")
    lines += ["Shares are of runs in which the claim holds (rules of `heli2dof.analysis.study.claims`, below), "
              "among the runs to which it applies (a verdict `n/a`, such as C1 without a constrained period, is "
              "left out; `n/a` in a cell: it applies to none). `undecided` and runs that could not start count as "
              "not holding, and a run that stopped early (any status but `completed`) fails C2 and counts as not "
              "completed: never a success. Brackets: 95 % Wilson score interval. The same random draws are used at every grid "
              "point and for every controller.", ""]
    lines += ["## Overall", ""] + overall_table(s) + [""]
    for e, fig in zip(s["by_key"], figs["keys"]):
        lines += [f"## Against `{e['column']}`", "", *key_table(e), ""]
        if fig is not None:
            lines += [f"![claims against {e['column']}]({fig})", ""]
    lines += ["## Error distributions", "", f"![error CDFs]({figs['cdf']})", ""]
    lines += ["## Worst run per controller", "",
              "Ranked by: C1 not holding, then the worst violation of the constraint, then the largest error "
              "over the last 5 s. The command reproduces the run (same metrics).", ""]
    for c, w in s["worst"].items():
        cl = ", ".join(f"{k} {v}" for k, v in w["claims"].items())
        lines += [f"- **{c}**: run {w['run']} (point {w['point']}, sample {w['sample']}): {w['status']}; {cl}; "
                  f"{_worst_text(w['worst_violation'])}; max |e1| over the last 5 s "
                  f"{w['final_max_abs_error']:.4g} rad", "", "  ```sh", f"  {w['command']}", "  ```", ""]
    lines += ["## Claim rules", ""] + [f"- **{k}**: {RULES[k]}" for k in CLAIMS] + [""]
    return "\n".join(lines)


__all__ = ["report", "summarise", "wilson", "share", "render", "plot_cdfs", "plot_key", "run_overrides"]
