"""Writing experiment results: JSON, CSV, a markdown table and PNG plots, each written atomically
(:func:`simthrow.io.atomic_write`); and the results page that summarises them all.

Plots are drawn with matplotlib's object API on an Agg canvas (no pyplot, no display needed).
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from simthrow.errors import SimthrowError
from simthrow.io import atomic_write, to_json

# --- output folder ---------------------------------------------------------------------------------


def prepare_out_dir(path: str | Path) -> Path:
    """Check, before any work, that files can be written into the folder ``path``: it is a writable
    folder, or it does not exist yet and its nearest existing ancestor is a writable folder (tested
    with a probe file). Nothing is created: the folder appears with the first result written into it
    (:func:`write_record`), so a run that fails leaves no empty folder behind."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SimthrowError(f"output folder {str(path)!r} is a file")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise SimthrowError(f"cannot write to output folder {str(path)!r}: {str(existing)!r} is a file")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=existing)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise SimthrowError(f"cannot write to output folder {str(path)!r}: {exc.strerror or exc}") from None
    return path


def check_out_file(path: str | Path, what: str = "output file") -> Path:
    """Check, before any work, that the file ``path`` can be written: not a folder, in a writable folder."""
    path = Path(path)
    if path.is_dir():
        raise SimthrowError(f"{what} {str(path)!r} is a folder; give a file name")
    prepare_out_dir(path.parent if str(path.parent) else Path("."))
    return path


# --- tables ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Table:
    """A table to write as CSV and markdown: column keys, headers and rows of plain values."""

    keys: tuple
    headers: tuple
    rows: tuple
    formats: tuple

    def csv(self) -> str:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.keys)
        for row in self.rows:
            writer.writerow(["" if v is None else (repr(float(v)) if isinstance(v, float) else v) for v in row])
        return buf.getvalue()

    def markdown(self) -> str:
        lines = ["| " + " | ".join(self.headers) + " |",
                 "|" + "|".join("---" if i == 0 else "---:" for i in range(len(self.headers))) + "|"]
        for row in self.rows:
            cells = [("" if v is None else fmt.format(v)) for v, fmt in zip(row, self.formats)]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"


def _guess(table, row) -> float:
    from simthrow.experiments.trials import shown_average_guess

    return shown_average_guess(row, getattr(table, "average_guess_kind", "eq11"))


def rsop_table_rows(table) -> Table:
    rows = tuple((r.procedure.capitalize(), r.best, r.average, _guess(table, r), r.success_pct, r.time_ms)
                 for r in table.rows)
    return Table(keys=("procedure", "best", "average", "average_guess", "success_pct", "time_ms"),
                 headers=("Procedure", "Best (m)", "Average (m)", "Average guess (m)", "Success (%)",
                          "Time (ms)"),
                 rows=rows, formats=("{}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.1f}", "{:.2f}"))


def ktop_sweep_rows(sweep) -> Table:
    rows = tuple((r.accel, r.best, r.average, _guess(sweep, r), r.rsop_guess, r.success_pct, r.time_ms)
                 for r in sweep.rows)
    return Table(keys=("accel", "best", "average", "average_guess", "rsop_guess", "success_pct", "time_ms"),
                 headers=("Accel (rad/s^2)", "Best (m)", "Average (m)", "Average guess (m)",
                          "RSOP guess (m)", "Success (%)", "Time (ms)"),
                 rows=rows, formats=("{:g}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.1f}", "{:.2f}"))


def rr_design_rows(design) -> Table:
    rows = tuple((o.A, o.L1, o.f, o.distance, o.workspace) for o in design.optima)
    return Table(keys=("A", "L1", "f", "distance", "workspace"),
                 headers=("A", "optimal L1 (m)", "f", "Dc (m)", "Ws (m^2)"),
                 rows=rows, formats=("{:g}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.4f}"))


def rr_design_grid_rows(design) -> Table:
    keys = ("L1", "distance", "workspace") + tuple(f"f_A{a:g}" for a in design.weights)
    rows = tuple((l1, d, w) + tuple(design.curves[a][i] for a in design.weights)
                 for i, (l1, d, w) in enumerate(zip(design.l1, design.distance, design.workspace)))
    return Table(keys=keys, headers=keys, rows=rows, formats=("{:.4f}",) * len(keys))


def sixr_design_rows(design) -> Table:
    rows = tuple((label, o.L2, o.L34, o.L56, o.distance) for label, o in
                 (("start", design.start), ("optimum (SLSQP)", design.optimum), ("best grid point", design.grid_best)))
    return Table(keys=("design", "L2", "L34", "L56", "distance"),
                 headers=("Design", "L2 (m)", "L34 (m)", "L56 (m)", "Distance (m)"),
                 rows=rows, formats=("{}", "{:.4f}", "{:.4f}", "{:.4f}", "{:.4f}"))


def sixr_design_grid_rows(design) -> Table:
    rows = tuple((l34, l56, l2, design.distance[i][j])
                 for i, l56 in enumerate(design.l56) for j, l34 in enumerate(design.l34)
                 for l2 in (design.total - l34 - l56,) if design.distance[i][j] is not None)
    return Table(keys=("L34", "L56", "L2", "distance"), headers=("L34", "L56", "L2", "distance"),
                 rows=rows, formats=("{:.4f}",) * 4)


def compare_rows(comparison) -> Table:
    rows = tuple((r.strategy, r.best, r.average, r.success_pct, r.hit_pct, r.time_ms) for r in comparison.rows)
    return Table(keys=("strategy", "best", "average", "success_pct", "hit_pct", "time_ms"),
                 headers=("Strategy", "Best (m)", "Average (m)", "Success (%)", "Optimum hit (%)",
                          "Time (ms)"),
                 rows=rows, formats=("{}", "{:.4f}", "{:.4f}", "{:.1f}", "{:.1f}", "{:.1f}"))


def pendulum_rows(curves) -> Table:
    rows = tuple(zip(curves.q, curves.eq11, curves.eq12, (int(r) for r in curves.reaches)))
    return Table(keys=("q", "eq11", "eq12", "reaches"), headers=("q", "eq11", "eq12", "reaches"),
                 rows=rows, formats=("{:.5f}", "{:.5f}", "{:.5f}", "{}"))


# --- plots -------------------------------------------------------------------------------------------


def _figure(width=6.4, height=4.0, ncols=1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols)
    return fig, axes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def rsop_plot(table) -> bytes:
    fig, ax = _figure()
    names = [r.procedure.capitalize() for r in table.rows]
    x = np.arange(len(names))
    w = 0.38
    ax.bar(x - w / 2, [_guess(table, r) for r in table.rows], w, label="average guess", color="0.7")
    ax.bar(x + w / 2, [r.average for r in table.rows], w, label="average after SQP", color="tab:blue")
    ax.axhline(max(r.best for r in table.rows), color="k", lw=0.8, ls="--", label="best")
    ax.set_xticks(x, names, rotation=45)
    ax.set_ylabel("distance (m)")
    ax2 = ax.twinx()
    ax2.plot(x, [r.success_pct for r in table.rows], "o-", color="tab:red", label="success")
    ax2.set_ylabel("success (%)", color="tab:red")
    ax.set_ylim(0, 1.3 * max(r.best for r in table.rows))
    ax2.set_ylim(0, 130)
    ax2.set_yticks(range(0, 101, 20))
    ax.set_title(f"RSOP procedures, {table.arm.upper()} arm ({table.trials} trials each)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", ncols=4, fontsize=8)
    return _png(fig)


def ktop_plot(sweeps) -> bytes:
    """Distance over the acceleration limit for one arm: one or more sweeps (e.g. without and with jerk)."""
    fig, ax = _figure()
    styles = ("-", "--", ":")
    for sweep, ls in zip(sweeps, styles):
        a = [r.accel for r in sweep.rows]
        tag = "" if sweep.jerk is None else f", jerk {sweep.jerk:g}"
        ax.plot(a, [r.best for r in sweep.rows], "o" + ls, color="tab:blue", label=f"best{tag}")
        ax.plot(a, [r.average for r in sweep.rows], "s" + ls, color="tab:orange", label=f"average{tag}")
        ax.plot(a, [r.rsop_guess for r in sweep.rows], "^" + ls, color="tab:green", ms=4,
                label=f"from RSOP optimum{tag}")
    ax.axhline(sweeps[0].rsop_optimum, color="k", lw=0.8, ls="-.", label="RSOP optimum")
    ax.set_xscale("log")
    ax.set_xlabel("acceleration limit (rad/s^2)")
    ax.set_ylabel("distance (m)")
    ax.set_title(f"KTOP sweep, {sweeps[0].arm.upper()} arm ({sweeps[0].procedure.capitalize()}, "
                 f"{sweeps[0].trials} trials)")
    ax.legend(fontsize=7)
    return _png(fig)


def rr_design_plot(design) -> bytes:
    fig, (ax, ax2) = _figure(width=10, height=4, ncols=2)
    l1 = np.array(design.l1)
    for a in design.weights:
        line, = ax.plot(l1, design.curves[a], label=f"A = {a:g}")
        opt = next(o for o in design.optima if o.A == a)
        ax.plot([opt.L1], [opt.f], "o", color=line.get_color())
    ax.set_xlabel("L1 (m)")
    ax.set_ylabel("f = A Ws/Ws_max + (1 - A) Dc/Dc_max")
    ax.set_title("RR design objective (Eq. 22); dots: optima")
    ax.legend(fontsize=8)
    ax2.plot(l1, design.distance, color="tab:blue", label="Dc: KTOP optimum (m)")
    ax2.set_xlabel("L1 (m)")
    ax2.set_ylabel("distance (m)", color="tab:blue")
    ax3 = ax2.twinx()
    ax3.plot(l1, design.workspace, color="tab:red", label="Ws (Eq. 21)")
    ax3.set_ylabel("workspace area (m^2)", color="tab:red")
    ax2.set_title(f"L = {design.total:g} m, qdot_max {design.velocity:.3g} rad/s, "
                  f"qddot_max {design.accel:g} rad/s^2", fontsize=9)
    return _png(fig)


def sixr_design_plot(design) -> bytes:
    fig, ax = _figure(width=6.0, height=5.0)
    l34 = np.array(design.l34)
    l56 = np.array(design.l56)
    z = np.array([[np.nan if v is None else v for v in row] for row in design.distance], dtype=float)
    cs = ax.contourf(l34, l56, z, levels=15, cmap="viridis")
    ax.contour(l34, l56, z, levels=15, colors="k", linewidths=0.3)
    fig.colorbar(cs, ax=ax, label="KTOP distance (m)")
    lo, hi, total = design.minimum, design.total / 2, design.total
    # The feasible hexagon: L34, L56 in [lo, hi] and L2 = total - L34 - L56 in [lo, hi].
    edge = [(lo, total - hi - lo), (lo, hi), (total - lo - hi, hi), (hi, total - lo - hi),
            (hi, lo), (total - hi - lo, lo), (lo, total - hi - lo)]
    ax.plot(*zip(*edge), color="k", lw=1.2)
    ax.annotate(f"L2 = {lo:g}", (0.5 * (total - lo - hi + hi), 0.5 * (hi + total - lo - hi)),
                rotation=-45, fontsize=8, ha="left", va="bottom")
    ax.annotate(f"L2 = {hi:g}", (0.5 * (lo + total - hi - lo), 0.5 * (total - hi - lo + lo)),
                rotation=-45, fontsize=8, ha="right", va="top")
    ax.plot([design.start.L34], [design.start.L56], "ws", mec="k", label="start (1/3 each)")
    ax.plot([design.optimum.L34], [design.optimum.L56], "r*", ms=14, mec="k",
            label=f"optimum: L2 {design.optimum.L2:.3f}, {design.optimum.distance:.3f} m")
    ax.set_xlim(lo - 0.02, hi + 0.02)
    ax.set_ylim(lo - 0.02, hi + 0.02)
    ax.set_xlabel("L34 (m)")
    ax.set_ylabel("L56 (m)")
    ax.set_title(f"6R design: L2 + L34 + L56 = {total:g} m, each in [{lo:g}, {hi:g}] m", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    return _png(fig)


def pendulum_plot(curves) -> bytes:
    fig, ax = _figure()
    q = np.degrees(np.array(curves.q))
    reaches = np.array(curves.reaches)
    ax.fill_between(q, 0, 1, where=~reaches, transform=ax.get_xaxis_transform(), color="0.9",
                    label="never reaches z = 0")
    ax.plot(q, curves.eq12, color="tab:orange", lw=2.5, label="Eq. 12")
    ax.plot(q, curves.eq11, color="tab:blue", lw=1.2, label="Eq. 11")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("joint angle q (deg); 0 = hanging down")
    ax.set_ylabel("objective (m)")
    ax.set_xticks(np.arange(-180, 181, 60))
    ax.set_title(f"One-link pendulum: length {curves.length:g} m, pivot at {curves.height:g} m, "
                 f"qdot = {curves.speed:.3g} rad/s", fontsize=9)
    ax.legend(fontsize=8)
    return _png(fig)


def compare_plot(comparisons) -> bytes:
    from matplotlib.ticker import NullFormatter

    fig, axes = _figure(width=4 * len(comparisons), height=3.8, ncols=len(comparisons))
    axes = np.atleast_1d(axes)
    times = [r.time_ms for c in comparisons for r in c.rows]
    span = (min(times) / 1.5, max(times) * 1.5)
    for ax, comp in zip(axes, comparisons):
        for r in comp.rows:
            marker = "o" if r.strategy.startswith("best_of") else ("s" if r.strategy == "multistart" else "D")
            label = (r.strategy.replace("best_of_", f"{comp.procedure.capitalize()} best of ")
                     .replace("differential_evolution", "differential evolution"))
            ax.plot(r.time_ms, r.hit_pct, marker, ms=7, label=label)
        ax.legend(fontsize=7, loc="lower right")
        ax.set_xscale("log")
        ax.set_xlim(*span)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-3, 108)
        ax.set_xlabel("time per solve (ms)")
        ax.set_ylabel("optimum hit rate (%)")
        ax.set_title(f"{comp.arm.upper()}: {comp.repeats} repeats", fontsize=10)
    return _png(fig)


# --- writing -----------------------------------------------------------------------------------------


def write_record(out_dir: Path, stem: str, record, table: Table | None = None, png: bytes | None = None,
                 extra_tables: dict | None = None) -> list:
    """Write ``stem.json`` (the record), ``stem.csv`` and ``stem.md`` (the table), ``stem.png``;
    ``extra_tables`` maps a suffix to another table written as ``stem_suffix.csv``. Returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def put(name, data):
        atomic_write(out_dir / name, data)
        written.append(out_dir / name)

    put(f"{stem}.json", to_json(record) + "\n")
    if table is not None:
        put(f"{stem}.csv", table.csv())
        put(f"{stem}.md", table.markdown())
    for suffix, extra in (extra_tables or {}).items():
        put(f"{stem}_{suffix}.csv", extra.csv())
    if png is not None:
        put(f"{stem}.png", png)
    return written


def write_rsop_table(out_dir, table, suffix: str = "") -> list:
    """``rsop_ARM{suffix}.*`` (suffix e.g. "_model" for the table under the model's bounds)."""
    return write_record(out_dir, f"rsop_{table.arm}{suffix}", table, rsop_table_rows(table), rsop_plot(table))


def write_ktop_sweeps(out_dir, sweeps, suffix: str = "") -> list:
    """Each sweep's JSON/CSV/markdown, and one plot per arm with all its sweeps (``ktop_ARM{suffix}.png``)."""
    written = []
    for s in sweeps:
        written += write_record(out_dir, _sweep_stem(s) + suffix, s, ktop_sweep_rows(s))
    by_arm: dict[str, list[Any]] = {}
    for s in sweeps:
        by_arm.setdefault(s.arm, []).append(s)
    for arm, group in by_arm.items():
        path = Path(out_dir) / f"ktop_{arm}{suffix}.png"
        atomic_write(path, ktop_plot(group))
        written.append(path)
    return written


def _sweep_stem(sweep) -> str:
    return f"ktop_{sweep.arm}" + ("" if sweep.jerk is None else f"_jerk{sweep.jerk:g}")


MODEL_SUFFIX = {"rsop": "_model", "ktop": "_feasible"}
"""File name suffixes of the results under the model's conditions (the model's bounds, feasible KTOP
guesses, Eq. 11 Average guess) next to the study's conditions, which keep the plain names."""


def write_rr_design(out_dir, design) -> list:
    return write_record(out_dir, "design_rr", design, rr_design_rows(design), rr_design_plot(design),
                        {"grid": rr_design_grid_rows(design)})


def write_sixr_design(out_dir, design) -> list:
    return write_record(out_dir, "design_6r", design, sixr_design_rows(design), sixr_design_plot(design),
                        {"grid": sixr_design_grid_rows(design)})


def write_pendulum(out_dir, curves) -> list:
    return write_record(out_dir, "pendulum", curves, None, pendulum_plot(curves),
                        {"curves": pendulum_rows(curves)})


def write_comparisons(out_dir, comparisons) -> list:
    written = []
    for c in comparisons:
        written += write_record(out_dir, f"global_{c.arm}", c, compare_rows(c))
    path = Path(out_dir) / "global.png"
    atomic_write(path, compare_plot(comparisons))
    return written + [path]


# --- the results page --------------------------------------------------------------------------------

_GUESS_TEXT = {"own": "the procedure's own objective", "eq11": "the Eq. 11 distance"}

RSOP_CONDITIONS = [
    "Each arm has two tables from the same random numbers. *Study's conditions* (the default of "
    "`simthrow experiment rsop` on the study arms): +-360 deg on every joint (`--bounds study`), and "
    "Average guess the mean at the guesses of each procedure's own objective (`--average-guess own`: "
    "Eq. 12, negative apex heights included, where the procedure uses Eq. 12). *Model's conditions*: "
    "the model's joint ranges (`--bounds model`: +-150 deg on the pitch joints) and Average guess the "
    "mean Eq. 11 distance of the guesses (`--average-guess eq11`). See docs/experiments.md for what "
    "each choice does.", ""]


def _pair(a, b, fmt="{:.1f}") -> str:
    return f"{fmt.format(a)} / {fmt.format(b)}"


def conditions_section(rsop, rsop_model, sweeps, sweeps_model) -> list:
    """The page's summary of the study's conditions against the model's, computed from the records."""
    lines = ["## The study's conditions and the model's", "",
             "On the study arms `simthrow experiment rsop` and `experiment ktop` run by default what the study "
             "is taken to have run (spec sections 3-4): the RSOP with +-360 deg on every joint (its Table 5 "
             "ranges, +-150 deg on the pitch joints, are titled \"KTOP analysis joint bounds\"), every random "
             "guess uniform within the position and velocity bounds (for the KTOP too, whether or not it "
             "meets Eq. 16), and as Average guess the mean of each procedure's own objective at its guesses. "
             "The model's conditions stay available (`--bounds model`, `--guesses feasible`, "
             "`--average-guess eq11`); both are on this page, from the same random numbers (the uniform and "
             "the feasible KTOP draw share their positions and speed signs). Cells below: *study / model*.",
             ""]
    model = {t.arm: t for t in rsop_model}
    pairs = [(t, model[t.arm]) for t in rsop if t.arm in model]
    if pairs:
        diff = max(abs(max(r.best for r in t.rows) - max(r.best for r in m.rows)) for t, m in pairs)
        lines += ["| Arm | RSOP Best, largest row difference (m) | Opt1 Success (%) | Opt2 Success (%) | "
                  "Opt9 Success (%) | Opt9 Average (m) | Opt2 Average guess (m) |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for t, m in pairs:
            d = max(abs(a.best - b.best) for a, b in zip(t.rows, m.rows))
            cells = [f"{d:.1e}"]
            for proc, field, fmt in (("opt1", "success_pct", "{:.1f}"), ("opt2", "success_pct", "{:.1f}"),
                                     ("opt9", "success_pct", "{:.1f}"), ("opt9", "average", "{:.4f}")):
                try:
                    cells.append(_pair(getattr(t.row(proc), field), getattr(m.row(proc), field), fmt))
                except KeyError:
                    cells.append("")
            try:
                cells.append(_pair(_guess(t, t.row("opt2")), _guess(m, m.row("opt2")), "{:.4f}"))
            except KeyError:
                cells.append("")
            lines.append(f"| {t.arm.upper()} | " + " | ".join(cells) + " |")
        same = diff <= 1e-4
        lines += ["", f"RSOP: the best distance of each table differs by {diff:.1e} m between the two bounds"
                  + (", so the optima do not sit on the pitch joints' +-150 deg bounds" if same else "")
                  + "; Success and Average change where inferior local "
                  "optima sat on those bounds (the 6R's shoulder, [solvers.md](solvers.md)). The Average "
                  "guess of a procedure with Eq. 12 and single guesses (Opt2, Opt4, Opt5, Opt6) is lower "
                  "under the study's reading, as the guesses that never land count with their negative apex "
                  "heights; for Eq. 11 procedures and best-of-N guesses (whose best guess lands) the two "
                  "readings agree.", ""]
    fmodel = {(s.arm, s.jerk): s for s in sweeps_model}
    kpairs = [(s, fmodel[(s.arm, s.jerk)]) for s in sweeps if (s.arm, s.jerk) in fmodel]
    if kpairs:
        kdiff = max(abs(a.best - b.best) for s, m in kpairs for a, b in zip(s.rows, m.rows))
        lines += ["| Arm, jerk | KTOP Best, largest row difference (m) | Average guess at the highest / lowest "
                  "limit (m) | Success at the lowest limit (%) | Average at the lowest limit (m) |",
                  "|---|---:|---:|---:|---:|"]
        for s, m in kpairs:
            d = max(abs(a.best - b.best) for a, b in zip(s.rows, m.rows))
            hi, lo = s.rows[0], s.rows[-1]
            mhi, mlo = m.rows[0], m.rows[-1]
            jerk = "none" if s.jerk is None else f"{s.jerk:g}"
            lines.append(f"| {s.arm.upper()}, {jerk} | {d:.1e} | "
                         f"{_guess(s, hi):.4f} / {_guess(s, lo):.4f} against {_guess(m, mhi):.4f} / "
                         f"{_guess(m, mlo):.4f} | {_pair(lo.success_pct, mlo.success_pct)} | "
                         f"{_pair(lo.average, mlo.average, '{:.4f}')} |")
        lines += ["", "KTOP: the uniform guesses' Average guess hardly depends on the acceleration limit (they "
                  "are the RSOP's guesses, and at low limits many of them break Eq. 16 and throw farther than "
                  "any feasible state), while the feasible guesses' falls with the limit. "
                  + (f"Best does not depend on the draw (at most {kdiff:.1e} m apart); " if kdiff <= 1e-4 else
                     f"Best differs by up to {kdiff:.1e} m between the draws; ")
                  + "Success and Average depend on it, in either direction per arm (Opt9 ranks the uniform "
                  "guesses by Eq. 12 alone, and the local solve then has to restore Eq. 16).", "",
                  "Not explained: this repository does not hold the study's own tables, so whether these are "
                  "its conditions is decided by the spec's definition of a random guess and the patterns "
                  "above, not by matching its numbers. The study ran MATLAB's fmincon SQP, simthrow runs SLSQP "
                  "(this page) or its compiled SQP; Opt3/Opt4 (the Eq. 13 constraint) and Opt5/Opt6 "
                  "(full-speed guesses) are the rows where the local solver matters most, and from the same "
                  "guesses simthrow's two solvers give the same Best and a Success a few points apart at "
                  "most (docs/experiments.md), so a larger difference to the study's table would point to "
                  "another reading of those procedures rather than to the solver.", ""]
    return lines


def _rsop_conditions(table) -> str:
    bounds = "+-360 deg on every joint" if table.bounds == "study" else "the model's joint ranges"
    return f"{bounds}, Average guess {_GUESS_TEXT[getattr(table, 'average_guess_kind', 'eq11')]}"

REGENERATE = "simthrow experiment all --local {local} --out docs/results --page docs/results.md"
"""The documented command that regenerates the results page and its assets (with its local solver)."""


def results_page(out_dir: Path, page: Path, *, rsop=(), sweeps=(), rr=None, sixr=None, pendulum=None,
                 comparisons=(), settings: dict | None = None, rsop_model=(), sweeps_model=()) -> str:
    """Markdown of the results page, linking the assets in ``out_dir`` relative to ``page``."""
    rel = Path(os.path.relpath(Path(out_dir).resolve(), Path(page).resolve().parent))

    def link(name):
        return (rel / name).as_posix()

    s = settings or {}
    lines = ["# Results: the study's experiments and design studies, reproduced", "",
             "Generated by `simthrow.experiments.report`; regenerate everything on this page with", "",
             f"    {REGENERATE.format(local=s.get('local', 'sqp'))}", "",
             f"Settings: {s.get('trials', '?')} trials per row, seed {s.get('seed', '?')}, "
             f"{s.get('jobs', '?')} worker processes ({s.get('backend', 'loky')}), local solver "
             f"{s.get('local', 'sqp')}. Distances in metres, "
             "times in milliseconds per optimisation (the mean over trials, measured inside the worker, "
             "guess generation included). A trial's distance is the Dc of its final release state, 0 if "
             "that state never reaches the landing plane; Success is the share of trials within 5 % of "
             "the best of that row. Each table's JSON, CSV and markdown sit next to its plot in "
             f"[`{rel.as_posix()}/`]({rel.as_posix()}/).", ""]
    if s.get("load") is not None:
        lines += ["Load average of the machine at the end of the run: "
                  + " / ".join(f"{v:.2f}" for v in s["load"]) + " (1, 5, 15 min); the times are those of a "
                  "machine with that load.", ""]
    if rsop_model or sweeps_model:
        lines += conditions_section(rsop, rsop_model, sweeps, sweeps_model)
    if rsop:
        lines += ["## RSOP: procedures Opt1..Opt11 (spec section 3)", ""]
        if rsop_model:
            lines += RSOP_CONDITIONS
        total_opt = sum(t.trials * len(t.rows) for t in rsop)
        total_wall = sum(t.wall_time_s for t in rsop)
        opt9 = [f"{t.arm.upper()} {t.row('opt9').time_ms:.2f} ms" for t in rsop
                if any(r.procedure == "opt9" for r in t.rows)]
        lines += [f"{total_opt} optimisations in {total_wall:.1f} s of wall time ({rsop[0].jobs} workers)."
                  + (f" Opt9 per optimisation: {', '.join(opt9)} (the study's MATLAB run: about 27 / 43 / "
                     "137 ms for the RR / RRR / 6R)." if opt9 else ""), ""]
        model = {t.arm: t for t in rsop_model}
        for t in rsop:
            lines += [f"### {t.arm.upper()} arm", ""]
            m = model.get(t.arm)
            if m is not None:
                lines += [f"Study's conditions ({_rsop_conditions(t)}):", ""]
            lines += [rsop_table_rows(t).markdown()]
            if m is not None:
                lines += [f"Model's conditions ({_rsop_conditions(m)}; files `rsop_{t.arm}_model.*`):", "",
                          rsop_table_rows(m).markdown()]
            lines += [f"![RSOP {t.arm}]({link(f'rsop_{t.arm}.png')})", ""]
    if sweeps:
        lines += ["## KTOP: acceleration sweep (spec section 4)", "",
                  "Guesses are Opt9's (best of 100 random states): *uniform* within the position and velocity "
                  "bounds, Eq. 16 met or not (the study's conditions, the default on the study arms), or "
                  "*feasible*: only states that meet Eq. 16 (the model's conditions, `--guesses feasible`). "
                  "*RSOP guess* is one local KTOP solve started from the RSOP optimum (the same under both). "
                  "Trials ending outside the limits count as distance 0.", ""]
        by_arm: dict[str, list[Any]] = {}
        for sw in sweeps:
            by_arm.setdefault(sw.arm, []).append(sw)
        model_sweeps: dict[str, list[Any]] = {}
        for sw in sweeps_model:
            model_sweeps.setdefault(sw.arm, []).append(sw)
        for arm, group in by_arm.items():
            lines += [f"### {arm.upper()} arm (RSOP optimum {group[0].rsop_optimum:.4f} m)", ""]
            for sw in group + model_sweeps.get(arm, []):
                title = "acceleration limit only" if sw.jerk is None else f"with jerk limit {sw.jerk:g} rad/s^3"
                if sweeps_model:
                    title += f", {sw.guesses} guesses, Average guess {_GUESS_TEXT[sw.average_guess_kind]}"
                lines += [f"{title}:", "", ktop_sweep_rows(sw).markdown()]
            lines += [f"![KTOP {arm}]({link(f'ktop_{arm}.png')})", ""]
    if rr is not None:
        lines += ["## RR design (spec section 6)", "",
                  f"Total reach L = {rr.total:g} m, L1 in [0, L] ({len(rr.l1)} grid points, optima refined "
                  f"by bounded Brent search), qdot_max = {rr.velocity:.4g} rad/s, qddot_max = {rr.accel:g} "
                  "rad/s^2. Each term of f = A Ws + (1 - A) Dc is normalised by its maximum over L1: "
                  f"Ws by pi L^2, Dc by {rr.distance_max:.4f} m. At L1 = 0 both joints sit at the "
                  "shoulder and their speeds add, which is why the distance is largest there.", "",
                  rr_design_rows(rr).markdown(), f"![RR design]({link('design_rr.png')})", ""]
    if sixr is not None:
        lines += ["## 6R design (spec section 6)", "",
                  f"L2 + L34 + L56 = {sixr.total:g} m, each >= {sixr.minimum:g} m and <= L/2 (triangle "
                  f"inequality); KTOP distance with qdot_max = {sixr.velocity:.4g} rad/s and qddot_max = "
                  f"{sixr.accel:g} rad/s^2 on every joint; grid spacing "
                  f"{sixr.l34[1] - sixr.l34[0]:.3f} m; optimum by SLSQP on (L34, L56) from 1/3 each "
                  f"({sixr.evaluations} design evaluations), each design point solved by the multi-start solve.",
                  "", sixr_design_rows(sixr).markdown(), f"![6R design]({link('design_6r.png')})", ""]
    if pendulum is not None:
        lines += ["## Eq. 11 and Eq. 12 on a one-link pendulum (spec section 1)", "",
                  f"A single link of length {pendulum.length:g} m on a hinge {pendulum.height:g} m above "
                  f"the landing plane (axis -y, q = 0 hanging down), turning at its full speed "
                  f"{pendulum.speed:.4g} rad/s; the release state is a function of q alone. In the grey "
                  "region the ball never reaches z = 0: Eq. 11 is flat (zero gradient), Eq. 12 is the "
                  "apex height and slopes toward valid throws. Farthest throw: "
                  f"{pendulum.best_distance:.4f} m at q = {math.degrees(pendulum.best_q):.1f} deg.", "",
                  f"![pendulum]({link('pendulum.png')})", ""]
    if comparisons:
        lines += ["## Past the study: best-of-N against global optimisers (RSOP)", "",
                  "Each strategy is repeated independently; *Success*: within 5 % of the best distance "
                  "any strategy found; *Optimum hit*: within 0.1 %. best_of_N runs N Opt9 trials and "
                  "keeps the farthest; multistart is simthrow's default solve (2000 random states, "
                  "SQP from the 12 best); differential_evolution is scipy's with default settings.", ""]
        for c in comparisons:
            lines += [f"### {c.arm.upper()} arm ({c.repeats} repeats, best known {c.best_known:.4f} m)", "",
                      compare_rows(c).markdown()]
        lines += [f"![global comparison]({link('global.png')})", ""]
    return "\n".join(lines)
